//! Checkpoints of a run (`DIR/checkpoint.selm`), from which `selm run CASE --resume DIR`
//! continues bit for bit.
//!
//! What one holds: the format and its version; the hash of the case it belongs to (the case
//! as read, overrides and seed included, `integrator.steps` left out so that a finished run
//! can be extended); the simulation state (`selm_core::SimState`: step, wrapped and
//! unwrapped positions, remap state, topology after bond breaking, the fluid's velocity
//! state in Regime I); the byte length of every
//! output file at that step (a record boundary); and the samples the `[analysis]` holds. The
//! random streams are counter-based, keyed by the step, so the step is their position.
//! Floats are stored as their bit patterns, so nothing is rounded.
//!
//! File: one line `selm-checkpoint 1 <FNV-1a 64 of the payload, hex>`, then the payload
//! (JSON). Written atomically: temporary file, fsync, rename, fsync of the directory.

use crate::hash::fnv1a;
use crate::output::Resume;
use anyhow::{bail, Context, Result};
use selm_core::analysis::Samples;
use selm_core::{SimState, Vec3};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

pub const FILE: &str = "checkpoint.selm";
pub const FORMAT: &str = "selm-checkpoint";
pub const VERSION: u64 = 1;

/// A checkpoint's content.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    pub case_hash: String,
    pub state: SimState,
    /// Output file name -> its length in bytes at the checkpoint.
    pub offsets: BTreeMap<String, u64>,
    /// Snapshot series -> the steps of the snapshots the run wrote up to the checkpoint
    /// (`None` in a checkpoint of a build that kept no such list).
    pub snapshots: Option<BTreeMap<String, Vec<u64>>>,
    pub analysis: Option<Samples>,
    /// The Green-Kubo correlator's state (`Correlator::state`), when the analysis has one:
    /// in the file only then, so checkpoints without it keep their bytes.
    pub green_kubo: Option<Vec<u64>>,
}

fn bits(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|x| json!(x.to_bits())).collect())
}
fn vec3_bits(v: &[Vec3]) -> Value {
    bits(&v.iter().flatten().copied().collect::<Vec<f64>>())
}
fn six_bits(v: &[[f64; 6]]) -> Value {
    bits(&v.iter().flatten().copied().collect::<Vec<f64>>())
}

fn floats(v: &Value, what: &str) -> Result<Vec<f64>> {
    v.as_array()
        .with_context(|| format!("checkpoint: {what} is not a list"))?
        .iter()
        .map(|x| {
            x.as_u64()
                .map(f64::from_bits)
                .with_context(|| format!("checkpoint: bad number in {what}"))
        })
        .collect()
}
fn vec3s(v: &Value, what: &str) -> Result<Vec<Vec3>> {
    let f = floats(v, what)?;
    if f.len() % 3 != 0 {
        bail!(
            "checkpoint: {what} has {} numbers, not a multiple of 3",
            f.len()
        );
    }
    Ok(f.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}
fn pairs(v: &Value, what: &str) -> Result<Vec<[f64; 2]>> {
    let f = floats(v, what)?;
    if f.len() % 2 != 0 {
        bail!("checkpoint: {what} has {} numbers, not even", f.len());
    }
    Ok(f.chunks(2).map(|c| [c[0], c[1]]).collect())
}
fn sixes(v: &Value, what: &str) -> Result<Vec<[f64; 6]>> {
    let f = floats(v, what)?;
    if f.len() % 6 != 0 {
        bail!(
            "checkpoint: {what} has {} numbers, not a multiple of 6",
            f.len()
        );
    }
    Ok(f.chunks(6)
        .map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]])
        .collect())
}

impl Checkpoint {
    /// Where the writers of a run continue from this checkpoint.
    pub fn resume(&self) -> Resume {
        Resume {
            offsets: self.offsets.clone(),
            listed: self.snapshots.is_some(),
            snapshots: self.snapshots.clone().unwrap_or_default(),
            step: self.state.step,
        }
    }

    fn payload(&self) -> Value {
        let s = &self.state;
        let mut v = json!({
            "format": FORMAT,
            "version": VERSION,
            "case_hash": self.case_hash,
            "step": s.step,
            "positions": vec3_bits(&s.positions),
            "origin": vec3_bits(&s.origin),
            "displacement": vec3_bits(&s.displacement),
            "images": s.images,
            "remaps": s.remaps,
            "topology": s.topology,
            "broken": s.broken,
            "fluid": bits(&s.fluid),
            "offsets": self.offsets,
            "snapshots": self.snapshots,
            "analysis": self.analysis.as_ref().map(|(t, st, ex, _)| json!({
                "time": bits(t), "stress": six_bits(st), "extension": six_bits(ex)
            })),
        });
        // stress control's state and samples: in the file only under it, so the checkpoints
        // of other protocols keep their bytes
        if let Some(c) = &s.shear_control {
            v["shear_control"] = bits(c);
        }
        if let Some((_, _, _, sh)) = self.analysis.as_ref().filter(|a| !a.3.is_empty()) {
            v["analysis"]["shear"] = bits(&sh.iter().flatten().copied().collect::<Vec<f64>>());
        }
        if let Some(g) = &self.green_kubo {
            v["green_kubo"] = json!(g);
        }
        v
    }

    /// Writes `DIR/checkpoint.selm` atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let body = serde_json::to_vec(&self.payload())?;
        let mut bytes = format!("{FORMAT} {VERSION} {:016x}\n", fnv1a(&body)).into_bytes();
        bytes.extend_from_slice(&body);
        crate::atomic::write_atomic(&dir.join(FILE), &bytes)
    }

    /// Reads and checks `DIR/checkpoint.selm`.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(FILE);
        let bytes = std::fs::read(&path).with_context(|| {
            format!(
                "no checkpoint to resume from: {} cannot be read (a run writes one every \
                 checkpoint.every steps and at its end)",
                path.display()
            )
        })?;
        let nl = bytes
            .iter()
            .position(|b| *b == b'\n')
            .with_context(|| format!("{}: not a selm checkpoint (no header)", path.display()))?;
        let head = String::from_utf8_lossy(&bytes[..nl]).to_string();
        let parts: Vec<&str> = head.split(' ').collect();
        if parts.len() != 3 || parts[0] != FORMAT {
            bail!(
                "{}: not a selm checkpoint (header '{head}')",
                path.display()
            );
        }
        if parts[1] != VERSION.to_string() {
            bail!(
                "{}: checkpoint format version {} is not supported; this selm reads version \
                 {VERSION}: resume with the selm that wrote it, or start the run again",
                path.display(),
                parts[1]
            );
        }
        let body = &bytes[nl + 1..];
        let sum = format!("{:016x}", fnv1a(body));
        if parts[2] != sum {
            bail!(
                "{}: checksum {} does not match the content ({sum}): the file is damaged; \
                 start the run again",
                path.display(),
                parts[2]
            );
        }
        let v: Value = serde_json::from_slice(body)
            .with_context(|| format!("{}: damaged payload", path.display()))?;
        let topology: Vec<Vec<bool>> =
            serde_json::from_value(v["topology"].clone()).context("checkpoint: bad topology")?;
        let offsets: BTreeMap<String, u64> =
            serde_json::from_value(v["offsets"].clone()).context("checkpoint: bad offsets")?;
        let snapshots: Option<BTreeMap<String, Vec<u64>>> =
            serde_json::from_value(v["snapshots"].clone()).context("checkpoint: bad snapshots")?;
        let analysis = match &v["analysis"] {
            Value::Null => None,
            a => Some((
                floats(&a["time"], "analysis time")?,
                sixes(&a["stress"], "analysis stress")?,
                sixes(&a["extension"], "analysis extension")?,
                match &a["shear"] {
                    Value::Null => Vec::new(),
                    x => pairs(x, "analysis shear")?,
                },
            )),
        };
        let green_kubo = match &v["green_kubo"] {
            Value::Null => None,
            g => Some(
                serde_json::from_value::<Vec<u64>>(g.clone())
                    .context("checkpoint: bad Green-Kubo correlator")?,
            ),
        };
        Ok(Checkpoint {
            case_hash: v["case_hash"].as_str().unwrap_or("").to_string(),
            state: SimState {
                step: v["step"].as_u64().context("checkpoint: no step")?,
                positions: vec3s(&v["positions"], "positions")?,
                origin: vec3s(&v["origin"], "origin")?,
                displacement: vec3s(&v["displacement"], "displacement")?,
                images: v["images"].as_i64().context("checkpoint: no images")?,
                remaps: v["remaps"].as_u64().context("checkpoint: no remaps")?,
                topology,
                broken: v["broken"]
                    .as_u64()
                    .context("checkpoint: no broken count")?,
                fluid: match &v["fluid"] {
                    Value::Null => Vec::new(),
                    f => floats(f, "fluid state")?,
                },
                shear_control: match &v["shear_control"] {
                    Value::Null => None,
                    c => match floats(c, "stress control")?[..] {
                        [strain, rate] => Some([strain, rate]),
                        _ => bail!("checkpoint: the stress control state is not (strain, rate)"),
                    },
                },
            },
            offsets,
            snapshots,
            analysis,
            green_kubo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_and_damage_is_refused() {
        let dir = std::env::temp_dir().join(format!("selm-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let c = Checkpoint {
            case_hash: "abc".into(),
            state: SimState {
                step: 42,
                positions: vec![[0.1, -2.5e-310, f64::MAX], [1.0 / 3.0, 0.0, -0.0]],
                origin: vec![[1.0; 3], [2.0; 3]],
                displacement: vec![[1e-17, 2.0, 3.0], [4.0, 5.0, 6.0]],
                images: -3,
                remaps: 7,
                topology: vec![vec![], vec![true, false]],
                broken: 1,
                fluid: vec![0.25, -1e-300],
                shear_control: Some([1.0 / 3.0, -2.5e-310]),
            },
            offsets: [("thermo.csv".to_string(), 123u64)].into(),
            snapshots: Some([("velocity".to_string(), vec![0, 100])].into()),
            analysis: Some((
                vec![0.5],
                vec![[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]],
                vec![[0.1; 6]],
                vec![[0.25, -1e-300]],
            )),
            green_kubo: Some(vec![6, 16, 2, 20, u64::MAX, 0]),
        };
        c.write(&dir).unwrap();
        let back = Checkpoint::read(&dir).unwrap();
        assert_eq!(
            back.state.positions[0][1].to_bits(),
            (-2.5e-310f64).to_bits()
        );
        assert_eq!(back.state.positions[1][2].to_bits(), (-0.0f64).to_bits());
        assert_eq!(back, c);
        // one flipped byte in the payload
        let path = dir.join(FILE);
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 10] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        let e = Checkpoint::read(&dir).unwrap_err().to_string();
        assert!(e.contains("does not match the content"), "{e}");
        // another version
        std::fs::write(&path, b"selm-checkpoint 9 0\n{}").unwrap();
        let e = Checkpoint::read(&dir).unwrap_err().to_string();
        assert!(e.contains("version 9 is not supported"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
