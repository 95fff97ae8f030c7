//! The core's errors, below every module that returns them: [`KeyError`] (the one
//! key-path error of the model, the parameters and the front ends' case readers: a key path
//! and what is wrong there, with `err` and `positive` to raise it), [`ForceError`] (a
//! term that cannot give its forces), [`SimError`] (a parameter refused, a run stopped with
//! its diagnosis, memory that cannot be had),
//! the fallible allocation of the large buffers ([`filled`]: an allocation that fails is an
//! error, not an abort) and how numbers and sizes are shown in messages.

use crate::geom::Vec3;

/// An input that cannot be used, with the key path it concerns (`particles[0].count`): what
/// a description, a parameter or a case file is refused with, by every front end. Shown
/// with a bounded path and message, so a value or key quoted from a huge input stays short.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}", bounded(&self.path, 200), bounded(&self.message, 600))]
pub struct KeyError {
    pub path: String,
    pub message: String,
}

impl KeyError {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        KeyError {
            path: path.into(),
            message: message.into(),
        }
    }
}

impl From<SimError> for KeyError {
    /// A parameter's error as it is; a simulation that cannot be bound as an error of the
    /// particles.
    fn from(e: SimError) -> Self {
        match e {
            SimError::Param(k) => k,
            other => KeyError::new("particles", other.to_string()),
        }
    }
}

/// An error at `path`.
pub(crate) fn err<T>(path: impl Into<String>, message: impl Into<String>) -> Result<T, KeyError> {
    Err(KeyError {
        path: path.into(),
        message: message.into(),
    })
}

/// A finite number > 0, or an error naming the path and the fix.
pub(crate) fn positive(path: &str, v: f64, fix: &str) -> Result<(), KeyError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        err(
            path,
            format!(
                "{} is not allowed: must be a finite number > 0; {fix}",
                show(v)
            ),
        )
    }
}

/// [`positive`] for each `(key, value, fix)` of a table at `path`, in order.
pub(crate) fn positive_keys(path: &str, keys: &[(&str, f64, &str)]) -> Result<(), KeyError> {
    keys.iter()
        .try_for_each(|&(key, v, fix)| positive(&format!("{path}.{key}"), v, fix))
}

/// At most `max` characters of `s`: a longer text (a value or key quoted from a huge input)
/// keeps its start and says how much was left out.
pub fn bounded(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        return s.to_string();
    }
    let keep: String = s.chars().take(max.saturating_sub(40)).collect();
    format!("{keep}... ({} more characters)", n - keep.chars().count())
}

/// A force term could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ForceError {
    #[error(
        "FENE bond {bond} (particles {i} and {j}) has length {length:.6} >= its maximum \
         extension r0 = {r0}: the energy is infinite there. Reduce dt or the force on it, \
         or raise r0"
    )]
    FeneOverstretched {
        bond: usize,
        i: usize,
        j: usize,
        length: f64,
        r0: f64,
    },
    /// A term supplied from outside the library (a front end's own force: a Python
    /// callable) that could not give its forces.
    #[error("the force term \"{term}\" failed: {message}")]
    External { term: String, message: String },
}

/// Why parameters were refused or a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter out of range: its key path in a case, "VALUE is not allowed: REASON".
    #[error("{0}")]
    Param(KeyError),
    #[error(
        "cannot allocate {what} ({}): the machine or the process's limit has no more \
         memory; use a coarser mesh or fewer particles, or run where more is available",
        self::bytes(*bytes)
    )]
    OutOfMemory { what: &'static str, bytes: u64 },
    /// The strain function of `protocol = "function"` failed, gave a non-finite value or a
    /// rate past its bound, or was never given.
    #[error("step {step} (t = {time} ns): the strain function: {message}")]
    StrainFunction {
        step: u64,
        time: f64,
        message: String,
    },
    #[error("step {step} (t = {time} ns): {source}")]
    Force {
        step: u64,
        time: f64,
        #[source]
        source: ForceError,
    },
    #[error(
        "step {step} (t = {time} ns): particle {particle} moved {cells:.3} dx in one step, \
         past guards.step_stop = {limit} dx: the run is unstable (reduce dt, or check the \
         forces on it)"
    )]
    Unstable {
        step: u64,
        time: f64,
        particle: usize,
        cells: f64,
        limit: f64,
    },
    #[error(
        "step {step} (t = {time} ns): {quantity} is not finite ({value}); the run stops \
         before writing it. Check {hint}"
    )]
    NonFiniteOutput {
        step: u64,
        time: f64,
        quantity: String,
        value: f64,
        hint: String,
    },
    #[error(
        "step {step} (t = {time} ns): particle {particle} has a non-finite {what} {value:?}; \
         the run is unstable (reduce dt, or check forces and parameters)"
    )]
    NonFinite {
        step: u64,
        time: f64,
        particle: usize,
        what: &'static str,
        value: Vec3,
    },
}

impl SimError {
    pub(crate) fn param(path: &str, value: impl ToString, reason: impl Into<String>) -> Self {
        SimError::Param(KeyError::new(
            path,
            format!(
                "{} is not allowed: {}",
                compact(value.to_string()),
                reason.into()
            ),
        ))
    }
}

/// A number as a message shows it: as written when short, else in exponent form (1e308
/// is not three hundred digits).
pub fn show(v: f64) -> String {
    compact(v.to_string())
}

fn compact(s: String) -> String {
    match s.parse::<f64>() {
        Ok(v) if s.len() > 16 => format!("{v:e}"),
        _ => s,
    }
}

/// How a derived quantity leaves the normal range of a double ("is not a number",
/// "overflows", "underflows"); `None` while it is normal (not inf, NaN, 0 or subnormal).
pub(crate) fn abnormal(q: f64) -> Option<&'static str> {
    if q.is_normal() {
        None
    } else if q.is_nan() {
        Some("is not a number")
    } else if q.is_infinite() {
        Some("overflows")
    } else {
        Some("underflows")
    }
}

/// A byte count for people.
pub fn bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1024f64.powi(3) {
        format!("{:.2} GiB", b / 1024f64.powi(3))
    } else if b >= 1024f64.powi(2) {
        format!("{:.1} MiB", b / 1024f64.powi(2))
    } else {
        format!("{:.0} kiB", (b / 1024.0).max(1.0))
    }
}

/// `n` copies of `v`, or an error naming `what` if the memory cannot be had.
pub fn filled<T: Clone>(n: usize, v: T, what: &'static str) -> Result<Vec<T>, SimError> {
    let mut out = Vec::new();
    out.try_reserve_exact(n)
        .map_err(|_| SimError::OutOfMemory {
            what,
            bytes: (n as u64).saturating_mul(std::mem::size_of::<T>() as u64),
        })?;
    out.resize(n, v);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_allocation_that_cannot_be_had_is_an_error_not_an_abort() {
        let e = filled(usize::MAX / 64, [0.0f64; 3], "a test buffer").unwrap_err();
        match e {
            SimError::OutOfMemory { what, bytes } => {
                assert_eq!(what, "a test buffer");
                assert!(bytes > 1 << 60);
            }
            other => panic!("{other:?}"),
        }
        assert!(e.to_string().contains("cannot allocate a test buffer"));
        assert_eq!(filled(3, 1u8, "small").unwrap(), vec![1, 1, 1]);
    }
}
