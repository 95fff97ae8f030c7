//! `--set key.path=value` and the sweep's typed values: a value put into the parsed TOML
//! tree at a key path (`a.b[2].c` or `a.b.2.c`), before the case is read from the tree.

use super::CaseError;

/// The segments of a key path: `particles[0].count` or `particles.0.count`; empty
/// segments, unclosed brackets and empty indices are refused with the expected form.
pub fn key_segments(key: &str) -> Result<Vec<String>, CaseError> {
    let bad = |why: &str| CaseError {
        path: "--set".into(),
        message: format!(
            "'{}' is not a key path ({why}); write e.g. integrator.steps or particles[0].count",
            super::bounded(key, 80)
        ),
    };
    if key.trim().is_empty() {
        return Err(bad("it is empty"));
    }
    let mut out = Vec::new();
    for part in key.split('.') {
        if part.is_empty() {
            return Err(bad("an empty segment"));
        }
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() && out.is_empty() {
            return Err(bad("it starts with an index"));
        }
        if !name.is_empty() {
            if name.contains(']') {
                return Err(bad("a ']' without '['"));
            }
            out.push(name.to_string());
        }
        while let Some(r) = rest.strip_prefix('[') {
            let Some(end) = r.find(']') else {
                return Err(bad("an unclosed '['"));
            };
            let idx = &r[..end];
            if idx.is_empty() || !idx.bytes().all(|b| b.is_ascii_digit()) {
                return Err(bad("an index must be a number"));
            }
            out.push(idx.to_string());
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return Err(bad("text after ']'"));
        }
    }
    Ok(out)
}

/// `key=value`: the value read as TOML (a number, string, array, inline table), else as a
/// string.
pub fn apply_override(root: &mut toml::Value, spec: &str) -> Result<(), CaseError> {
    let Some((key, raw)) = spec.split_once('=') else {
        return Err(CaseError {
            path: "--set".into(),
            message: format!(
                "'{spec}' is not key.path=value; write e.g. --set integrator.steps=500"
            ),
        });
    };
    let value: toml::Value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    apply_value(root, key, value)
}

/// Puts `value` at `key` (tables on the way are made; an array index must exist).
pub fn apply_value(root: &mut toml::Value, key: &str, value: toml::Value) -> Result<(), CaseError> {
    let parts = key_segments(key)?;
    let mut cur = root;
    let n = parts.len();
    for (i, p) in parts.into_iter().enumerate() {
        let last = i + 1 == n;
        cur = match cur {
            toml::Value::Table(t) => {
                if last {
                    t.insert(p, value);
                    return Ok(());
                }
                t.entry(p)
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let idx: usize = p.parse().map_err(|_| CaseError {
                    path: key.into(),
                    message: format!("'{p}' is not an array index"),
                })?;
                let len = a.len();
                let Some(slot) = a.get_mut(idx) else {
                    return Err(CaseError {
                        path: key.into(),
                        message: format!("index {idx} is out of range (length {len})"),
                    });
                };
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => {
                return Err(CaseError {
                    path: key.into(),
                    message: format!("'{p}' is inside a value that is not a table"),
                })
            }
        };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_paths_are_read_or_refused_with_the_form() {
        assert_eq!(
            key_segments("particles[0].count").unwrap(),
            ["particles", "0", "count"]
        );
        assert_eq!(key_segments("a.b.2.c").unwrap(), ["a", "b", "2", "c"]);
        assert_eq!(key_segments("m[1][2]").unwrap(), ["m", "1", "2"]);
        for bad in [
            "mesh..cells",
            "mesh.",
            ".mesh",
            "",
            "a[",
            "a[]",
            "a[x]",
            "a]b",
            "[0]",
            "a[0]b",
        ] {
            let e = key_segments(bad).unwrap_err();
            assert_eq!(e.path, "--set", "{bad}");
            assert!(
                e.message.contains("is not a key path"),
                "{bad}: {}",
                e.message
            );
        }
    }
}
