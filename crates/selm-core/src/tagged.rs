//! Tagged choices of the description (builders, bond, angle and pair types, shear
//! protocols), below every module that declares one: one enum per choice, made by the `tagged!` registry macro, whose entries name a case tag
//! value and the type that holds that variant's keys. With the `serde` feature each enum is
//! read from a table whose tag key (`builder = "gel"`, `type = "fene"`) picks the variant;
//! the variant's own keys are read with their paths kept (serde's internally tagged enums
//! buffer the table and lose them), so an error names `particles[0].count`, and a key
//! another variant uses is reported as not used by this one.

/// Separates an inner key path from its message inside a serde error message, so that the
/// front end can join it to the outer path (see [`split_path`]).
#[cfg(feature = "serde")]
const MARK: char = '\u{1}';

/// The path and message of an error raised at `outer` whose message may carry a path of its
/// own, relative to `outer` (what a tagged variant reports): `("particles[0].count",
/// "missing ...")`.
pub fn split_path(outer: &str, message: &str) -> (String, String) {
    let mut path = if outer == "." || outer.is_empty() {
        String::new()
    } else {
        outer.to_string()
    };
    let mut msg = message;
    while let Some(rest) = msg.strip_prefix('\u{1}') {
        let Some((inner, tail)) = rest.split_once('\u{1}') else {
            break;
        };
        if !inner.is_empty() && inner != "." {
            if !path.is_empty() && !inner.starts_with('[') {
                path.push('.');
            }
            path.push_str(inner);
        }
        msg = tail;
    }
    (path, msg.to_string())
}

/// A serde message as one line: formats that add the key ("\nin `a.b`") or a newline have
/// it cut (the path is reported apart).
pub fn clean(message: &str) -> String {
    message
        .split("\nin `")
        .next()
        .unwrap_or(message)
        .trim()
        .to_string()
}

/// The keys a table of type `T` takes (the fields serde's derive names), read without a
/// value: the schema as data, for front ends that mirror it (the Python classes' test) and
/// for tests that iterate it.
#[cfg(feature = "serde")]
pub fn fields_of<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
    use serde::de::Visitor;
    #[derive(Debug)]
    struct Found(&'static [&'static str]);
    impl std::fmt::Display for Found {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "{:?}", self.0)
        }
    }
    impl std::error::Error for Found {}
    impl serde::de::Error for Found {
        fn custom<M: std::fmt::Display>(_: M) -> Self {
            Found(&[])
        }
    }
    struct Lister;
    impl<'de> serde::Deserializer<'de> for Lister {
        type Error = Found;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Found> {
            Err(Found(&[]))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Found> {
            Err(Found(fields))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }
    match T::deserialize(Lister) {
        Err(Found(fields)) => fields,
        Ok(_) => &[],
    }
}

/// Reads a tagged table: the tag picks the variant, `variant(name, deserializer)` reads its
/// keys (`None` for a name it does not know).
#[cfg(feature = "serde")]
pub(crate) fn deserialize<'de, D, T>(
    d: D,
    tag: &'static str,
    what: &'static str,
    names: &'static [&'static str],
    variant: impl FnOnce(
        &str,
        serde_value::ValueDeserializer<D::Error>,
    ) -> Option<Result<T, serde_path_to_error::Error<D::Error>>>,
) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::de::Error;
    use serde::Deserialize;
    use serde_value::Value;
    let mut table: std::collections::BTreeMap<String, Value> =
        std::collections::BTreeMap::deserialize(d)?;
    let quoted = || {
        names
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let at = |path: &str, msg: String| D::Error::custom(format!("{MARK}{path}{MARK}{msg}"));
    let name = match table.remove(tag) {
        None => {
            return Err(at(
                tag,
                format!("missing: give the {what}, one of {}", quoted()),
            ))
        }
        Some(Value::String(s)) => s,
        Some(other) => {
            return Err(at(
                tag,
                format!("{other:?} is not a name; give one of {}", quoted()),
            ))
        }
    };
    let rest = Value::Map(
        table
            .into_iter()
            .map(|(k, v)| (Value::String(k), v))
            .collect(),
    );
    let Some(result) = variant(&name, serde_value::ValueDeserializer::new(rest)) else {
        return Err(at(
            tag,
            format!("unknown {what} \"{name}\"; supported: {}", quoted()),
        ));
    };
    result.map_err(|e| {
        let inner = e.path().to_string();
        let msg = clean(&e.into_inner().to_string());
        let (mut path, mut msg) = split_path(&inner, &msg);
        if let Some(rest) = msg.strip_prefix("unknown field `") {
            let (field, expected) = rest.split_once('`').unwrap_or((rest, ""));
            let takes = expected
                .trim_start_matches(", ")
                .trim_start_matches("expected one of ")
                .trim_start_matches("expected ")
                .replace('`', "");
            let takes = if takes.starts_with("there are no fields") {
                "no other keys".to_string()
            } else {
                takes
            };
            // (the path already ends at the unknown key)
            if path.is_empty() {
                path = field.to_string();
            }
            msg = format!("is not used by {tag} = \"{name}\" (it takes {takes}); remove it");
        } else if let Some(rest) = msg.strip_prefix("missing field `") {
            let field = rest.split('`').next().unwrap_or(rest);
            path = join(&path, field);
            msg = format!("missing: {tag} = \"{name}\" needs it");
        }
        at(&path, msg)
    })
}

#[cfg(feature = "serde")]
fn join(path: &str, field: &str) -> String {
    if path.is_empty() {
        field.to_string()
    } else {
        format!("{path}.{field}")
    }
}

/// `tagged! { enum Name: Trait, tag "key", what "thing" { Variant = "name" => Type, ... } }`:
/// the enum of a choice with one newtype variant per entry, its names, and `spec()` giving
/// the variant's value as the choice's trait object.
macro_rules! tagged {
    (
        $(#[$meta:meta])*
        pub enum $name:ident: $trait:path, tag $tag:literal, what $what:literal {
            $($(#[$vmeta:meta])* $variant:ident = $vname:literal => $ty:ty),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize))]
        #[cfg_attr(feature = "serde", serde(tag = $tag))]
        pub enum $name {
            $($(#[$vmeta])* #[cfg_attr(feature = "serde", serde(rename = $vname))] $variant($ty),)+
        }

        impl $name {
            /// The names a case may give.
            pub const NAMES: &'static [&'static str] = &[$($vname),+];
            /// The name of this variant.
            pub fn name(&self) -> &'static str {
                match self {
                    $(Self::$variant(_) => $vname,)+
                }
            }
            /// The keys the variant `name` takes besides the tag (`None`: no such variant).
            #[cfg(feature = "serde")]
            pub fn keys_of(name: &str) -> Option<&'static [&'static str]> {
                match name {
                    $($vname => Some($crate::tagged::fields_of::<$ty>()),)+
                    _ => None,
                }
            }

            /// The variant's value through the choice's trait.
            pub fn spec(&self) -> &dyn $trait {
                match self {
                    $(Self::$variant(v) => v,)+
                }
            }
        }

        #[cfg(feature = "serde")]
        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                $crate::tagged::deserialize(d, $tag, $what, Self::NAMES, |name, de| {
                    match name {
                        $($vname => Some(serde_path_to_error::deserialize(de).map(Self::$variant)),)+
                        _ => None,
                    }
                })
            }
        }
    };
}

pub(crate) use tagged;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inner_paths_join_the_outer_one() {
        assert_eq!(
            split_path("particles[0]", "\u{1}count\u{1}missing"),
            ("particles[0].count".to_string(), "missing".to_string())
        );
        assert_eq!(
            split_path("particles[0]", "\u{1}positions[2]\u{1}bad"),
            ("particles[0].positions[2]".to_string(), "bad".to_string())
        );
        assert_eq!(
            split_path(".", "plain message"),
            (String::new(), "plain message".to_string())
        );
    }
}
