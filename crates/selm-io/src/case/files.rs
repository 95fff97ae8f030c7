//! Structure files in a case: `builder = "lammps_data"` (a LAMMPS data file: atom styles
//! atomic, bond, angle, molecular, full; Atoms, Bonds, Angles; image flags; orthogonal or
//! triclinic boxes with an xz tilt) and `builder = "xyz"` (extended XYZ positions), read
//! relative to the case file's directory and turned into the core's `structure` group
//! (positions, a species each, bonds and triples by the case's types, the box). The core
//! knows no file formats: this is where they are read. Errors name the file and line.
//!
//! Keys of `lammps_data`: `file`, `atom_style` (default: the `# style` comment of the
//! Atoms line), `atom_types = { 1 = "bead", ... }` (species by atom type; default
//! "type1", ...), `bond_types = { 1 = "fene" }`, `angle_types = { 1 = "bend" }` (every type
//! used needs one), `scale` (nm per length unit of the file, default 1: real units' A is
//! 0.1). Keys of `xyz`: `file`, `elements = { C = "bead" }` (species by the first column;
//! default the name itself), `frame` (default 0), `scale`.

use super::CaseError;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Value;

fn fail<T>(path: String, message: String) -> Result<T, CaseError> {
    Err(CaseError { path, message })
}

/// Text of a file as a message quotes it: control and other non-printable characters
/// escaped (a binary file's bytes never reach the terminal raw: they can carry escape
/// sequences) and at most [`QUOTED`] characters of it.
fn shown(s: &str) -> String {
    let escaped: String = s
        .chars()
        .flat_map(|c| {
            if c.is_control() || c == '\u{feff}' || c == '\u{fffd}' {
                c.escape_unicode().collect::<Vec<char>>()
            } else {
                vec![c]
            }
        })
        .collect();
    let n = escaped.chars().count();
    if n <= QUOTED {
        escaped
    } else {
        let keep: String = escaped.chars().take(QUOTED).collect();
        format!("{keep}... ({} more characters)", n - QUOTED)
    }
}

/// The most characters of a file's line a message quotes.
pub const QUOTED: usize = 40;

/// One structure read from a file: what the core's `structure` table holds.
#[derive(Debug, Default, PartialEq)]
pub struct Read {
    pub positions: Vec<[f64; 3]>,
    pub species: Vec<String>,
    pub bonds: BTreeMap<String, Vec<[i64; 2]>>,
    pub angles: BTreeMap<String, Vec<[i64; 3]>>,
    pub cell: Option<[f64; 3]>,
    pub xz_tilt: Option<f64>,
}

impl Read {
    fn table(self, source: &str) -> Value {
        let mut t = toml::map::Map::new();
        let floats = |v: &[f64]| Value::Array(v.iter().map(|x| Value::Float(*x)).collect());
        let ints = |v: &[i64]| Value::Array(v.iter().map(|x| Value::Integer(*x)).collect());
        t.insert("builder".into(), Value::String("structure".into()));
        t.insert(
            "positions".into(),
            Value::Array(self.positions.iter().map(|p| floats(p)).collect()),
        );
        t.insert(
            "species".into(),
            Value::Array(self.species.into_iter().map(Value::String).collect()),
        );
        let mut b = toml::map::Map::new();
        for (k, v) in self.bonds {
            b.insert(k, Value::Array(v.iter().map(|p| ints(p)).collect()));
        }
        t.insert("bonds".into(), Value::Table(b));
        let mut a = toml::map::Map::new();
        for (k, v) in self.angles {
            a.insert(k, Value::Array(v.iter().map(|p| ints(p)).collect()));
        }
        t.insert("angles".into(), Value::Table(a));
        if let Some(c) = self.cell {
            t.insert("cell".into(), floats(&c));
        }
        if let Some(x) = self.xz_tilt {
            t.insert("xz_tilt".into(), Value::Float(x));
        }
        t.insert("source".into(), Value::String(source.into()));
        Value::Table(t)
    }
}

/// Replaces every `lammps_data` and `xyz` group of `tree` by the structure its file holds
/// (paths relative to `base`). Returns the tree the case's identity is computed from: the
/// groups as written, each with the hash of its file's bytes (`file_fnv`), or None when the
/// case has no file groups.
pub fn read_structures(tree: &mut Value, base: Option<&Path>) -> Result<Option<Value>, CaseError> {
    let Some(groups) = tree.get("particles").and_then(|p| p.as_array()) else {
        return Ok(None);
    };
    let is_file = |g: &Value| {
        matches!(
            g.get("builder").and_then(|b| b.as_str()),
            Some("lammps_data" | "xyz")
        )
    };
    if !groups.iter().any(is_file) {
        // nothing to read: no copy of the tree (every case and sweep point comes here)
        return Ok(None);
    }
    let mut identity = tree.clone();
    let mut out = Vec::with_capacity(groups.len());
    for (g, grp) in groups.iter().enumerate() {
        if !is_file(grp) {
            out.push(grp.clone());
            continue;
        }
        let builder = grp.get("builder").and_then(|b| b.as_str()).unwrap_or("");
        let path = format!("particles[{g}]");
        let t = grp.as_table().expect("a group is a table");
        let allowed: &[&str] = if builder == "xyz" {
            &["builder", "file", "elements", "frame", "scale", "species"]
        } else {
            &[
                "builder",
                "file",
                "atom_style",
                "atom_types",
                "bond_types",
                "angle_types",
                "scale",
            ]
        };
        for k in t.keys() {
            if !allowed.contains(&k.as_str()) {
                return fail(
                    format!("{path}.{k}"),
                    format!(
                        "unknown field `{k}` of builder = \"{builder}\"; it takes {allowed:?} \
                         (see docs/case-file.md)"
                    ),
                );
            }
        }
        let Some(file) = t.get("file").and_then(|f| f.as_str()) else {
            return fail(
                format!("{path}.file"),
                "missing: give the file's path (relative to the case file)".into(),
            );
        };
        let Some(base) = base else {
            return fail(
                format!("{path}.file"),
                "a structure file needs the case file's directory (read the case from a file)"
                    .into(),
            );
        };
        let full = base.join(file);
        let bytes = std::fs::read(&full).map_err(|e| CaseError {
            path: format!("{path}.file"),
            message: format!("cannot read {}: {e}", full.display()),
        })?;
        let lossy = String::from_utf8_lossy(&bytes);
        // a byte-order mark (editors on Windows write one) is no part of the first line
        let text = lossy.strip_prefix('\u{feff}').unwrap_or(&lossy);
        let scale = match t.get("scale") {
            None => 1.0,
            Some(v) => match v.as_float().or(v.as_integer().map(|i| i as f64)) {
                Some(s) if s.is_finite() && s > 0.0 => s,
                _ => {
                    return fail(
                        format!("{path}.scale"),
                        format!("{v} is not allowed: give nm per length unit of the file, > 0"),
                    )
                }
            },
        };
        let source = full.display().to_string();
        let read = if builder == "xyz" {
            read_xyz(text, &source, t, &path, scale)?
        } else {
            read_lammps(text, &source, t, &path, scale)?
        };
        let mut table = read.table(file);
        if builder == "xyz" {
            if let (Some(s), Value::Table(tt)) = (t.get("species"), &mut table) {
                // one species for all: the group key, as for the other builders
                let n = tt["positions"].as_array().map_or(0, |p| p.len());
                tt.insert("species".into(), Value::Array(vec![s.clone(); n]));
            }
        }
        out.push(table);
        if let Some(Value::Table(it)) = identity
            .get_mut("particles")
            .and_then(|p| p.as_array_mut())
            .and_then(|a| a.get_mut(g))
        {
            it.insert(
                "file_fnv".into(),
                Value::String(format!("{:016x}", crate::hash::fnv1a(&bytes))),
            );
        }
    }
    tree.as_table_mut()
        .expect("a case is a table")
        .insert("particles".into(), Value::Array(out));
    Ok(Some(identity))
}

/// A map key -> name from `t[key]` (`{ 1 = "bead" }`), for messages at `path.key`.
fn names(t: &toml::Table, key: &str, path: &str) -> Result<BTreeMap<String, String>, CaseError> {
    let mut m = BTreeMap::new();
    if let Some(v) = t.get(key) {
        let Some(tab) = v.as_table() else {
            return fail(
                format!("{path}.{key}"),
                format!("{v} is not a table; give {key} = {{ 1 = \"NAME\", ... }}"),
            );
        };
        for (k, n) in tab {
            let Some(n) = n.as_str() else {
                return fail(
                    format!("{path}.{key}.{k}"),
                    format!("{n} is not a name (a string)"),
                );
            };
            m.insert(k.clone(), n.to_string());
        }
    }
    Ok(m)
}

/// Numbers of a data line, or the error naming the file and line.
fn numbers<T: std::str::FromStr>(
    words: &[&str],
    source: &str,
    line: usize,
    what: &str,
) -> Result<Vec<T>, CaseError> {
    words
        .iter()
        .map(|w| {
            w.parse::<T>().map_err(|_| CaseError {
                path: format!("{source}:{line}"),
                message: format!("\"{}\" is not a number ({what})", shown(w)),
            })
        })
        .collect()
}

/// Finite real numbers of a data line (coordinates, box bounds: "nan" and "inf" parse as
/// numbers but are none of these), or the error naming the file and line.
fn reals(words: &[&str], source: &str, line: usize, what: &str) -> Result<Vec<f64>, CaseError> {
    let v: Vec<f64> = numbers(words, source, line, what)?;
    if let Some((w, _)) = words.iter().zip(&v).find(|(_, x)| !x.is_finite()) {
        return fail(
            format!("{source}:{line}"),
            format!("\"{}\" is not a finite number ({what})", shown(w)),
        );
    }
    Ok(v)
}

fn read_lammps(
    text: &str,
    source: &str,
    t: &toml::Table,
    path: &str,
    scale: f64,
) -> Result<Read, CaseError> {
    let at = |line: usize| format!("{source}:{line}");
    let lines: Vec<&str> = text.lines().collect();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    let mut lo_hi = [[0.0f64; 2]; 3];
    let mut have_box = [false; 3];
    let mut tilt = [0.0f64; 3];
    let mut sections: BTreeMap<String, (usize, String)> = BTreeMap::new();
    // the header: from the second line to the first section name
    let is_section = |w: &str| {
        [
            "Masses",
            "Atoms",
            "Velocities",
            "Bonds",
            "Angles",
            "Dihedrals",
            "Impropers",
        ]
        .contains(&w)
            || w.ends_with("Coeffs")
    };
    let mut k = 1;
    while k < lines.len() {
        let l = lines[k].split('#').next().unwrap_or("").trim();
        let words: Vec<&str> = l.split_whitespace().collect();
        if words.is_empty() {
            k += 1;
            continue;
        }
        if is_section(words[0])
            || (words.len() >= 2 && is_section(&format!("{} {}", words[0], words[1])))
        {
            break;
        }
        let n = k + 1;
        match words.as_slice() {
            [c, "atoms"] | [c, "bonds"] | [c, "angles"] | [c, "dihedrals"] | [c, "impropers"] => {
                let v: usize = numbers(&[c], source, n, "a count")?[0];
                counts.insert(words[1], v);
            }
            [_, "atom", "types"]
            | [_, "bond", "types"]
            | [_, "angle", "types"]
            | [_, "dihedral", "types"]
            | [_, "improper", "types"] => {}
            [a, b, lo, hi] if lo.ends_with("lo") && hi.ends_with("hi") => {
                let axis = match *lo {
                    "xlo" => 0,
                    "ylo" => 1,
                    "zlo" => 2,
                    _ => return fail(at(n), format!("\"{}\" is not a box line", shown(l))),
                };
                let v: Vec<f64> = reals(&[a, b], source, n, "a box bound")?;
                lo_hi[axis] = [v[0], v[1]];
                have_box[axis] = true;
            }
            [a, b, c, "xy", "xz", "yz"] => {
                let v: Vec<f64> = reals(&[a, b, c], source, n, "a tilt factor")?;
                tilt = [v[0], v[1], v[2]];
            }
            _ => {
                return fail(
                    at(n),
                    format!(
                        "\"{}\" is not a header line of a LAMMPS data file",
                        shown(l)
                    ),
                )
            }
        }
        k += 1;
    }
    // the sections: a name line, a blank line, then lines up to a blank line or the end
    while k < lines.len() {
        let raw = lines[k];
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            k += 1;
            continue;
        }
        let name = l.to_string();
        let comment = raw
            .split_once('#')
            .map(|(_, c)| c.trim().to_string())
            .unwrap_or_default();
        k += 1;
        while k < lines.len() && lines[k].trim().is_empty() {
            k += 1;
        }
        let first = k;
        while k < lines.len() && !lines[k].trim().is_empty() {
            k += 1;
        }
        sections.insert(name, (first, comment));
    }
    if !have_box.iter().all(|b| *b) {
        return fail(
            source.to_string(),
            "the header has no xlo xhi, ylo yhi and zlo zhi lines: the box is needed".into(),
        );
    }
    if tilt[0] != 0.0 || tilt[2] != 0.0 {
        return fail(
            source.to_string(),
            format!(
                "the box has xy = {} and yz = {}: only an xz tilt (shear along x with the \
                 gradient along z) is supported",
                selm_core::error::show(tilt[0]),
                selm_core::error::show(tilt[2])
            ),
        );
    }
    let section_lines = |name: &str, count: usize| -> Result<Vec<(usize, Vec<&str>)>, CaseError> {
        let Some((first, _)) = sections.get(name) else {
            return fail(
                source.to_string(),
                format!(
                    "the header says {count} {} but there is no {name} section",
                    name.to_lowercase()
                ),
            );
        };
        // the header's count sizes nothing before the body confirms it
        let body = lines[(*first).min(lines.len())..]
            .iter()
            .take_while(|l| !l.trim().is_empty())
            .count();
        if body < count {
            return fail(
                format!("{source}:{}", first + body + 1),
                format!("the {name} section ends after {body} of its {count} lines"),
            );
        }
        let mut out = Vec::with_capacity(count);
        for i in 0..count {
            let n = first + i;
            let words: Vec<&str> = lines
                .get(n)
                .map(|l| {
                    l.split('#')
                        .next()
                        .unwrap_or("")
                        .split_whitespace()
                        .collect()
                })
                .unwrap_or_default();
            if words.is_empty() {
                return fail(
                    format!("{source}:{}", n + 1),
                    format!("the {name} section ends after {i} of its {count} lines"),
                );
            }
            out.push((n + 1, words));
        }
        Ok(out)
    };
    let n_atoms = counts.get("atoms").copied().unwrap_or(0);
    if n_atoms == 0 {
        return fail(
            source.to_string(),
            "the header says 0 atoms (or has no atoms line)".into(),
        );
    }
    let style = match t.get("atom_style").and_then(|s| s.as_str()) {
        Some(s) => s.to_string(),
        None => sections
            .get("Atoms")
            .map(|(_, c)| c.clone())
            .filter(|c| !c.is_empty())
            .ok_or_else(|| CaseError {
                path: format!("{path}.atom_style"),
                message: format!(
                    "{source} does not say its atom style (no `# style` after Atoms); give \
                     atom_style = \"molecular\" (or atomic, bond, angle, full)"
                ),
            })?,
    };
    // columns of the type and of x, after the id
    let (type_col, x_col) = match style.as_str() {
        "atomic" => (1, 2),
        "bond" | "angle" | "molecular" => (2, 3),
        "full" => (2, 4),
        s => {
            return fail(
                format!("{path}.atom_style"),
                format!(
                    "\"{}\" (for {source}) is not supported; use atomic, bond, angle, \
                     molecular or full",
                    shown(s)
                ),
            )
        }
    };
    let atom_types = names(t, "atom_types", path)?;
    let l = [0, 1, 2].map(|a| lo_hi[a][1] - lo_hi[a][0]);
    let atom_lines = section_lines("Atoms", n_atoms)?;
    let mut atoms: Vec<(i64, [f64; 3], String, usize)> = Vec::with_capacity(atom_lines.len());
    for (n, w) in atom_lines {
        if w.len() < x_col + 3 {
            return fail(
                format!("{source}:{n}"),
                format!(
                    "{} columns; atom style {style} has at least {}",
                    w.len(),
                    x_col + 3
                ),
            );
        }
        let id: i64 = numbers(&w[..1], source, n, "an atom id")?[0];
        let ty = w[type_col].to_string();
        let mut x: Vec<f64> = reals(&w[x_col..x_col + 3], source, n, "a coordinate")?;
        let img: Vec<i64> = if w.len() >= x_col + 6 {
            numbers(&w[x_col + 3..x_col + 6], source, n, "an image flag")?
        } else {
            vec![0, 0, 0]
        };
        // unwrapped: image flags in the (triclinic) lattice, then from the box's origin
        x[0] += img[0] as f64 * l[0] + img[2] as f64 * tilt[1];
        x[1] += img[1] as f64 * l[1];
        x[2] += img[2] as f64 * l[2];
        let p = [0, 1, 2].map(|a| (x[a] - lo_hi[a][0]) * scale);
        let species = match atom_types.get(&ty) {
            Some(s) => s.clone(),
            None if atom_types.is_empty() => format!("type{ty}"),
            None => {
                return fail(
                    format!("{source}:{n}"),
                    format!(
                        "atom type {} has no entry in {path}.atom_types; add {} = \"NAME\"",
                        shown(&ty),
                        shown(&ty)
                    ),
                )
            }
        };
        atoms.push((id, p, species, n));
    }
    atoms.sort_by_key(|a| a.0);
    if let Some(w) = atoms.windows(2).find(|w| w[0].0 == w[1].0) {
        return fail(
            format!("{source}:{}", w[1].3),
            format!("atom id {} appears twice", w[1].0),
        );
    }
    let index = |id: i64, n: usize, what: &str| -> Result<i64, CaseError> {
        atoms
            .binary_search_by_key(&id, |a| a.0)
            .map(|i| i as i64)
            .map_err(|_| CaseError {
                path: format!("{source}:{n}"),
                message: format!(
                    "{what} refers to atom {id}, which the Atoms section does not have"
                ),
            })
    };
    let mut read = Read {
        cell: Some(l.map(|v| v * scale)),
        xz_tilt: (tilt[1] != 0.0).then_some(tilt[1] * scale),
        ..Default::default()
    };
    for (kind, section, arity, key) in [
        ("bond", "Bonds", 2, "bond_types"),
        ("angle", "Angles", 3, "angle_types"),
    ] {
        let count = counts.get(&*section.to_lowercase()).copied().unwrap_or(0);
        if count == 0 {
            continue;
        }
        let map = names(t, key, path)?;
        for (n, w) in section_lines(section, count)? {
            if w.len() < 2 + arity {
                return fail(
                    format!("{source}:{n}"),
                    format!(
                        "{} columns; a {kind} line is: id type {}",
                        w.len(),
                        if arity == 2 {
                            "atom1 atom2"
                        } else {
                            "atom1 atom2 atom3"
                        }
                    ),
                );
            }
            let ty = w[1];
            let Some(name) = map.get(ty) else {
                return fail(
                    format!("{source}:{n}"),
                    format!(
                        "{kind} type {} has no entry in {path}.{key}; add {key} = {{ {} = \"NAME\" }} \
                         (a [{}s.NAME] of the case)",
                        shown(ty),
                        shown(ty),
                        if arity == 2 { "bond" } else { "angle" }
                    ),
                );
            };
            let ids: Vec<i64> = numbers(&w[2..2 + arity], source, n, "an atom id")?;
            let what = format!("{kind} {}", w[0]);
            if arity == 2 {
                let p = [index(ids[0], n, &what)?, index(ids[1], n, &what)?];
                read.bonds.entry(name.clone()).or_default().push(p);
            } else {
                let p = [
                    index(ids[0], n, &what)?,
                    index(ids[1], n, &what)?,
                    index(ids[2], n, &what)?,
                ];
                read.angles.entry(name.clone()).or_default().push(p);
            }
        }
    }
    for (_, p, s, _) in atoms {
        read.positions.push(p);
        read.species.push(s);
    }
    Ok(read)
}

fn read_xyz(
    text: &str,
    source: &str,
    t: &toml::Table,
    path: &str,
    scale: f64,
) -> Result<Read, CaseError> {
    let frame = match t.get("frame") {
        None => 0,
        Some(v) => match v.as_integer() {
            Some(f) if f >= 0 => f as usize,
            _ => {
                return fail(
                    format!("{path}.frame"),
                    format!("{v} is not allowed: give a frame index >= 0"),
                )
            }
        },
    };
    let elements = names(t, "elements", path)?;
    let lines: Vec<&str> = text.lines().collect();
    let mut k = 0;
    for f in 0..=frame {
        let Some(head) = lines.get(k) else {
            return fail(
                source.to_string(),
                format!("has {f} frames; {path}.frame = {frame} asks for frame {frame}"),
            );
        };
        let n: usize = numbers(&[head.trim()], source, k + 1, "the atom count")?[0];
        if f < frame {
            k = k.saturating_add(n).saturating_add(2);
            continue;
        }
        let comment = lines.get(k + 1).copied().unwrap_or("");
        let mut read = Read::default();
        // Lattice="a1 a2 a3 b1 b2 b3 c1 c2 c3": a = (L1,0,0), b = (0,L2,0), c = (xz,0,L3)
        if let Some(rest) = comment.split("Lattice=\"").nth(1) {
            let v: Vec<f64> = reals(
                &rest
                    .split('"')
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .collect::<Vec<_>>(),
                source,
                k + 2,
                "a lattice component",
            )?;
            if v.len() != 9 {
                return fail(
                    format!("{source}:{}", k + 2),
                    format!("Lattice has {} numbers, not 9", v.len()),
                );
            }
            let off = [v[1], v[2], v[3], v[5], v[7]];
            if off.iter().any(|x| *x != 0.0) {
                return fail(
                    format!("{source}:{}", k + 2),
                    "the lattice is not (L1,0,0), (0,L2,0), (xz,0,L3): only an xz tilt is supported".into(),
                );
            }
            read.cell = Some([v[0] * scale, v[4] * scale, v[8] * scale]);
            read.xz_tilt = (v[6] != 0.0).then_some(v[6] * scale);
        }
        // Properties=species:S:1:pos:R:3:...: the columns of the name and the position
        let (mut name_col, mut pos_col) = (0, 1);
        if let Some(rest) = comment.split("Properties=").nth(1) {
            let spec: Vec<&str> = rest
                .split_whitespace()
                .next()
                .unwrap_or("")
                .split(':')
                .collect();
            let mut col = 0;
            for p in spec.chunks(3) {
                if p.len() < 3 {
                    break;
                }
                let width: usize = p[2].parse().unwrap_or(1);
                if width > 64 {
                    return fail(
                        format!("{source}:{}", k + 2),
                        format!(
                            "Properties: the column `{}` is {} wide; extended XYZ columns are \
                             at most a few numbers wide",
                            shown(p[0]),
                            shown(p[2])
                        ),
                    );
                }
                match p[0] {
                    "species" => name_col = col,
                    "pos" => pos_col = col,
                    _ => {}
                }
                col += width;
            }
        }
        for i in 0..n {
            let ln = k + 3 + i;
            let Some(l) = lines.get(ln - 1) else {
                return fail(
                    source.to_string(),
                    format!("frame {frame} ends after {i} of its {n} atoms"),
                );
            };
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.len() < (pos_col + 3).max(name_col + 1) {
                return fail(
                    format!("{source}:{ln}"),
                    format!("{} columns; a position needs {}", w.len(), pos_col + 3),
                );
            }
            let x: Vec<f64> = reals(&w[pos_col..pos_col + 3], source, ln, "a coordinate")?;
            read.positions
                .push([x[0] * scale, x[1] * scale, x[2] * scale]);
            let e = w[name_col];
            read.species
                .push(elements.get(e).cloned().unwrap_or_else(|| e.to_string()));
        }
        return Ok(read);
    }
    unreachable!("the loop returns at the frame")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two chains in a tilted box, with bonds and an angle (tests/hostile_structures.rs
    /// reads the same file).
    const DATA: &str = include_str!("../../tests/data/two-chains.data");

    fn table(s: &str) -> toml::Table {
        s.parse().unwrap()
    }

    #[test]
    fn a_lammps_data_file_is_read_with_images_tilt_and_types() {
        let t = table(
            "builder = \"lammps_data\"\nfile = \"x\"\natom_types = { 1 = \"bead\", 2 = \"end\" }\n\
             bond_types = { 1 = \"fene\" }\nangle_types = { 1 = \"bend\" }\nscale = 0.5",
        );
        let r = read_lammps(DATA, "chains.data", &t, "particles[0]", 0.5).unwrap();
        // ids sorted; atom 1 unwrapped by its z image (z + 30, x + the tilt 6), then from
        // the origin (0, 0, -5), times 0.5
        assert_eq!(
            r.positions[0],
            [(1.0 + 6.0) * 0.5, 10.0 * 0.5, (-4.0 + 30.0 + 5.0) * 0.5]
        );
        assert_eq!(r.positions[2], [29.0 * 0.5, 5.0, 29.0 * 0.5]);
        assert_eq!(r.species, ["bead", "end", "bead", "end"]);
        assert_eq!(r.bonds["fene"], vec![[0, 1], [1, 2], [2, 3]]);
        assert_eq!(r.angles["bend"], vec![[0, 1, 2]]);
        assert_eq!(r.cell, Some([15.0, 10.0, 15.0]));
        assert_eq!(r.xz_tilt, Some(3.0));
    }

    #[test]
    fn bad_lammps_data_files_get_one_message_each() {
        let t = table("atom_types = { 1 = \"bead\", 2 = \"end\" }\nbond_types = { 1 = \"fene\" }\nangle_types = { 1 = \"bend\" }");
        let msg = |text: &str, t: &toml::Table| {
            read_lammps(text, "f.data", t, "particles[0]", 1.0)
                .unwrap_err()
                .to_string()
        };
        // a missing section
        let no_angles = DATA.split("Angles").next().unwrap();
        let m = msg(no_angles, &t);
        assert!(
            m.contains("the header says 1 angles but there is no Angles section"),
            "{m}"
        );
        // an atom index out of range (line 30: the second bond)
        let m = msg(&DATA.replace("2 1 2 3\n", "2 1 2 9\n"), &t);
        assert!(
            m.starts_with(
                "f.data:30: bond 2 refers to atom 9, which the Atoms section does not have"
            ),
            "{m}"
        );
        // a type without a mapping (line 24: atom 2, of type 2; line 29: the first bond)
        let only_bead = table("atom_types = { 1 = \"bead\" }\nbond_types = { 1 = \"fene\" }\nangle_types = { 1 = \"bend\" }");
        let m = msg(DATA, &only_bead);
        assert!(
            m.starts_with("f.data:24: atom type 2 has no entry in particles[0].atom_types"),
            "{m}"
        );
        let m = msg(
            DATA,
            &table("atom_types = { 1 = \"a\", 2 = \"b\" }\nangle_types = { 1 = \"bend\" }"),
        );
        assert!(
            m.contains("f.data:29: bond type 1 has no entry in particles[0].bond_types"),
            "{m}"
        );
        // a short Atoms section, a bad number, another tilt
        let m = msg(&DATA.replace("4 2 2 15.0 5.0 5.0 0 0 0\n", ""), &t);
        assert!(
            m.contains("the Atoms section ends after 3 of its 4 lines"),
            "{m}"
        );
        let m = msg(&DATA.replace("29.0 10.0 24.0", "29.0 ten 24.0"), &t);
        assert!(
            m.starts_with("f.data:22: \"ten\" is not a number (a coordinate)"),
            "{m}"
        );
        let m = msg(
            &DATA.replace("0.0 6.0 0.0 xy xz yz", "1.0 6.0 0.0 xy xz yz"),
            &t,
        );
        assert!(m.contains("only an xz tilt"), "{m}");
    }

    #[test]
    fn an_extended_xyz_frame_is_read() {
        let text = "2\nLattice=\"10 0 0 0 12 0 2 0 14\" Properties=species:S:1:pos:R:3 step=0\n\
                    C 1 2 3\nO 4 5 6\n1\nstep=1\nC 0 0 0\n";
        let t = table("elements = { C = \"bead\" }");
        let r = read_xyz(text, "f.xyz", &t, "particles[0]", 1.0).unwrap();
        assert_eq!(r.positions, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(r.species, ["bead", "O"]);
        assert_eq!((r.cell, r.xz_tilt), (Some([10.0, 12.0, 14.0]), Some(2.0)));
        let r = read_xyz(text, "f.xyz", &table("frame = 1"), "particles[0]", 1.0).unwrap();
        assert_eq!((r.positions.len(), r.cell), (1, None));
        let m = read_xyz(text, "f.xyz", &table("frame = 3"), "particles[0]", 1.0)
            .unwrap_err()
            .to_string();
        assert!(m.contains("has 2 frames"), "{m}");
    }
}
