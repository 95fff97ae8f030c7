//! The named interaction types of a description (`[bonds.NAME]`, `[angles.NAME]`) and the
//! shear protocol (`[shear]`): registries of their variants, each a type with the keys it
//! takes and the behaviour its trait states.

use super::{derived, err, positive, ModelError};
use crate::forces::{
    Bonds, CosineAngle, Fene, Force, GaussianWell, Harmonic, TangentBending, Triples,
};
use crate::geom::{Cell, Vec3};
use crate::noise::Streams;
use crate::shear::{Schedule, Segment, ShearProtocol, MAX_SEGMENTS};
use crate::tagged::tagged;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// What a pair-bond type does in a description.
pub trait BondSpec {
    /// Its parameters in range; errors name `path.key`.
    fn check(&self, path: &str) -> Result<(), ModelError>;
    /// A term of these bonds over `pairs`, named `name` (outputs, events, dependencies).
    fn bonds(&self, pairs: Vec<[usize; 2]>, name: &str) -> Box<dyn Force>;
    /// `count` dimers at equilibrium for this potential (see [`crate::builders::random_dimers`]).
    fn random_dimers(
        &self,
        count: usize,
        kt: f64,
        cell: &Cell,
        streams: &Streams,
        first: usize,
    ) -> (Vec<Vec3>, Vec<[usize; 2]>);
    /// The extension a bond cannot reach, if it has one (a bond must start below it).
    fn max_extension(&self) -> Option<f64> {
        None
    }
}

/// [`BondSpec`] for any potential: the term and the dimers are generic.
macro_rules! bond_spec_common {
    () => {
        fn bonds(&self, pairs: Vec<[usize; 2]>, name: &str) -> Box<dyn Force> {
            Box::new(Bonds::new(pairs, *self).named(name))
        }
        fn random_dimers(
            &self,
            count: usize,
            kt: f64,
            cell: &Cell,
            streams: &Streams,
            first: usize,
        ) -> (Vec<Vec3>, Vec<[usize; 2]>) {
            crate::builders::random_dimers(count, self, kt, cell, streams, first)
        }
    };
}

impl BondSpec for Fene {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.stiffness"),
            self.stiffness,
            "give the spring constant K [amu/ns^2]",
        )?;
        positive(
            &format!("{path}.max_extension"),
            self.max_extension,
            "give r0 [nm]",
        )?;
        let r0 = self.max_extension;
        let key = format!("{path}.max_extension");
        derived(&key, r0, "r0^2", r0 * r0)?;
        derived(
            &key,
            r0,
            "the energy scale K r0^2",
            self.stiffness * r0 * r0,
        )
    }
    fn max_extension(&self) -> Option<f64> {
        Some(self.max_extension)
    }
    bond_spec_common!();
}

impl BondSpec for Harmonic {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.stiffness"),
            self.stiffness,
            "give the spring constant K [amu/ns^2]",
        )?;
        let l = self.rest_length;
        if !(l.is_finite() && l >= 0.0) {
            return err(
                format!("{path}.rest_length"),
                format!("{l} is not allowed: must be >= 0"),
            );
        }
        if l > 0.0 {
            let key = format!("{path}.rest_length");
            derived(&key, l, "l^2", l * l)?;
            derived(&key, l, "the energy scale K l^2", self.stiffness * l * l)?;
        }
        Ok(())
    }
    bond_spec_common!();
}

impl BondSpec for GaussianWell {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.stiffness"),
            self.stiffness,
            "give the spring constant K [amu/ns^2]",
        )?;
        positive(
            &format!("{path}.rest_length"),
            self.rest_length,
            "give r0 [nm]",
        )?;
        positive(&format!("{path}.width"), self.width, "give sigma [nm]")?;
        positive(
            &format!("{path}.break_at"),
            self.break_at,
            "give the breaking extension in widths (the paper: 3)",
        )?;
        let (w, key) = (self.width, format!("{path}.width"));
        derived(&key, w, "sigma^2", w * w)?;
        derived(&key, w, "the well depth K sigma^2", self.stiffness * w * w)?;
        derived(
            &key,
            w,
            "the breaking extension break_at sigma",
            self.break_at * w,
        )?;
        let r0 = self.rest_length;
        derived(&format!("{path}.rest_length"), r0, "r0^2", r0 * r0)
    }
    bond_spec_common!();
}

tagged! {
    /// A pair-bond type (`[bonds.NAME]`, `type = ...`).
    pub enum BondType: BondSpec, tag "type", what "bond type" {
        /// phi = -(1/2) K r0^2 ln(1 - r^2/r0^2) (eq. 8.8).
        Fene = "fene" => Fene,
        /// phi = K/2 (r - l)^2 (eq. 8.11).
        Harmonic = "harmonic" => Harmonic,
        /// The gel's breakable well (eq. 8.19).
        GaussianWell = "gaussian_well" => GaussianWell,
    }
}

/// What a three-body type does in a description.
pub trait AngleSpec {
    /// Its parameters in range; errors name `path.key`.
    fn check(&self, path: &str) -> Result<(), ModelError>;
    /// A term of these triples, named `name`.
    fn triples(&self, triples: Vec<[usize; 3]>, name: &str) -> Box<dyn Force>;
}

impl AngleSpec for TangentBending {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.stiffness"),
            self.stiffness,
            "give K [amu nm^2/ns^2] (an energy)",
        )
    }
    fn triples(&self, triples: Vec<[usize; 3]>, name: &str) -> Box<dyn Force> {
        Box::new(Triples::new(triples, *self).named(name))
    }
}

/// phi = -K cos(theta - theta0) as a case gives it: theta0 in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct CosineAngleSpec {
    /// K [amu nm^2 ns^-2].
    pub stiffness: f64,
    /// theta0 [degrees].
    pub angle: f64,
}

impl CosineAngleSpec {
    pub fn potential(&self) -> CosineAngle {
        CosineAngle {
            stiffness: self.stiffness,
            angle: self.angle.to_radians(),
        }
    }
}

impl AngleSpec for CosineAngleSpec {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.stiffness"),
            self.stiffness,
            "give K [amu nm^2/ns^2] (an energy)",
        )?;
        let deg = self.angle;
        if !(deg.is_finite() && (0.0..=180.0).contains(&deg)) {
            return err(
                format!("{path}.angle"),
                format!("{deg} is not allowed: give theta0 in degrees, 0 to 180"),
            );
        }
        Ok(())
    }
    fn triples(&self, triples: Vec<[usize; 3]>, name: &str) -> Box<dyn Force> {
        Box::new(Triples::new(triples, self.potential()).named(name))
    }
}

tagged! {
    /// A three-body type (`[angles.NAME]`, `type = ...`).
    pub enum AngleType: AngleSpec, tag "type", what "angle type" {
        /// phi = (K/2) |tau_ij - tau_jk|^2 (eq. 8.12): prefers a straight i-j-k.
        Bending = "bending" => TangentBending,
        /// phi = -K cos(theta - theta0) (eq. 8.20).
        Cosine = "cosine" => CosineAngleSpec,
    }
}

/// What a shear protocol is in a description.
pub trait ShearSpecification {
    /// The protocol, with its parameters and directions checked (key paths `shear.*`).
    fn protocol(&self) -> Result<ShearProtocol, ModelError>;
}

/// Flow along x1 and gradient along x3 are the only directions: anything else is refused
/// with the fix.
fn directions(flow: &str, gradient: &str) -> Result<(), ModelError> {
    if flow != "x1" || gradient != "x3" {
        let (key, v) = if flow != "x1" {
            ("shear.flow", flow)
        } else {
            ("shear.gradient", gradient)
        };
        return err(
            key,
            format!(
                "\"{v}\" is not supported: flow is along x1 and the gradient along x3 \
                 (flow = \"x1\", gradient = \"x3\"); rotate the case's coordinates to match"
            ),
        );
    }
    Ok(())
}

#[cfg_attr(not(feature = "serde"), allow(dead_code))]
fn x1() -> String {
    "x1".into()
}
#[cfg_attr(not(feature = "serde"), allow(dead_code))]
fn x3() -> String {
    "x3".into()
}

/// `protocol = "none"`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct NoShear {
    /// Accepted for symmetry with the other protocols; nothing starts.
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: f64,
    #[cfg_attr(feature = "serde", serde(default = "x1"))]
    pub flow: String,
    #[cfg_attr(feature = "serde", serde(default = "x3"))]
    pub gradient: String,
}

impl ShearSpecification for NoShear {
    fn protocol(&self) -> Result<ShearProtocol, ModelError> {
        directions(&self.flow, &self.gradient)?;
        Ok(ShearProtocol::None)
    }
}

/// `protocol = "steady"`: gamma_dot = rate from `start` on.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SteadyShear {
    /// gamma_dot [1/ns].
    pub rate: f64,
    /// [ns] (default 0).
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: f64,
    #[cfg_attr(feature = "serde", serde(default = "x1"))]
    pub flow: String,
    #[cfg_attr(feature = "serde", serde(default = "x3"))]
    pub gradient: String,
}

impl ShearSpecification for SteadyShear {
    fn protocol(&self) -> Result<ShearProtocol, ModelError> {
        directions(&self.flow, &self.gradient)?;
        Ok(ShearProtocol::Steady {
            rate: self.rate,
            start: self.start,
        })
    }
}

/// `protocol = "oscillatory"`: strain amplitude sin(omega (t - start)).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct OscillatoryShear {
    /// gamma0.
    pub amplitude: f64,
    /// w [rad/ns].
    pub omega: f64,
    /// [ns] (default 0).
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: f64,
    #[cfg_attr(feature = "serde", serde(default = "x1"))]
    pub flow: String,
    #[cfg_attr(feature = "serde", serde(default = "x3"))]
    pub gradient: String,
}

impl ShearSpecification for OscillatoryShear {
    fn protocol(&self) -> Result<ShearProtocol, ModelError> {
        directions(&self.flow, &self.gradient)?;
        Ok(ShearProtocol::Oscillatory {
            amplitude: self.amplitude,
            omega: self.omega,
            start: self.start,
        })
    }
}

/// What a segment of a schedule is in a description (`[[shear.segment]]`).
pub trait SegmentSpecification {
    /// The segment, its keys checked (errors name `path.key`).
    fn segment(&self, path: &str) -> Result<Segment, ModelError>;
}

fn finite(path: &str, key: &str, v: f64, what: &str) -> Result<f64, ModelError> {
    if v.is_finite() {
        Ok(v)
    } else {
        err(
            format!("{path}.{key}"),
            format!("{v} is not allowed: give {what}"),
        )
    }
}

fn duration(path: &str, d: f64) -> Result<f64, ModelError> {
    if d.is_finite() && d > 0.0 {
        Ok(d)
    } else {
        err(
            format!("{path}.duration"),
            format!("{d} is not allowed: give the segment's duration [ns] > 0"),
        )
    }
}

/// `type = "steady"`: gamma_dot = rate [1/ns] for `duration` [ns] (start-up; a negative rate
/// shears back).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SteadySegment {
    pub rate: f64,
    pub duration: f64,
}

impl SegmentSpecification for SteadySegment {
    fn segment(&self, path: &str) -> Result<Segment, ModelError> {
        Ok(Segment::Steady {
            rate: finite(path, "rate", self.rate, "the shear rate [1/ns]")?,
            duration: duration(path, self.duration)?,
        })
    }
}

/// `type = "rest"`: no shear for `duration` [ns] (cessation, relaxation).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RestSegment {
    pub duration: f64,
}

impl SegmentSpecification for RestSegment {
    fn segment(&self, path: &str) -> Result<Segment, ModelError> {
        Ok(Segment::Rest {
            duration: duration(path, self.duration)?,
        })
    }
}

/// `type = "step"`: the strain jumps by `strain` (gamma0) at once, every point moving
/// affinely (Regime II).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct StepSegment {
    pub strain: f64,
}

impl SegmentSpecification for StepSegment {
    fn segment(&self, path: &str) -> Result<Segment, ModelError> {
        let strain = finite(path, "strain", self.strain, "the step's strain gamma0")?;
        if strain == 0.0 {
            return err(
                format!("{path}.strain"),
                "0 is not allowed: a step of no strain does nothing; give gamma0 != 0 or remove \
                 the segment",
            );
        }
        Ok(Segment::Step { strain })
    }
}

/// `type = "oscillatory"`: s = s0 + amplitude e^(-decay tau) sin(omega tau) for `duration`
/// (any amplitude; `decay` [1/ns] default 0).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct OscillatorySegment {
    pub amplitude: f64,
    pub omega: f64,
    #[cfg_attr(feature = "serde", serde(default))]
    pub decay: f64,
    pub duration: f64,
}

impl SegmentSpecification for OscillatorySegment {
    fn segment(&self, path: &str) -> Result<Segment, ModelError> {
        let omega = self.omega;
        if !(omega.is_finite() && omega > 0.0) {
            return err(
                format!("{path}.omega"),
                format!("{omega} is not allowed: give the angular frequency [rad/ns] > 0"),
            );
        }
        let decay = self.decay;
        if !(decay.is_finite() && decay >= 0.0) {
            return err(
                format!("{path}.decay"),
                format!("{decay} is not allowed: give the amplitude's decay rate [1/ns] >= 0"),
            );
        }
        Ok(Segment::Oscillatory {
            amplitude: finite(path, "amplitude", self.amplitude, "the strain amplitude")?,
            omega,
            decay,
            duration: duration(path, self.duration)?,
        })
    }
}

tagged! {
    /// A segment of a schedule (`[[shear.segment]]`, `type = ...`).
    pub enum SegmentType: SegmentSpecification, tag "type", what "shear segment" {
        Steady = "steady" => SteadySegment,
        Rest = "rest" => RestSegment,
        Step = "step" => StepSegment,
        Oscillatory = "oscillatory" => OscillatorySegment,
    }
}

/// `protocol = "schedule"`: the `[[shear.segment]]` tables one after another from `start`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ScheduleShear {
    pub segment: Vec<SegmentType>,
    /// [ns] (default 0).
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: f64,
    #[cfg_attr(feature = "serde", serde(default = "x1"))]
    pub flow: String,
    #[cfg_attr(feature = "serde", serde(default = "x3"))]
    pub gradient: String,
}

impl ShearSpecification for ScheduleShear {
    fn protocol(&self) -> Result<ShearProtocol, ModelError> {
        directions(&self.flow, &self.gradient)?;
        if self.segment.is_empty() {
            return err(
                "shear.segment",
                "no segments: give [[shear.segment]] tables, each with type = \"steady\", \
                 \"rest\", \"step\" or \"oscillatory\"",
            );
        }
        if self.segment.len() > MAX_SEGMENTS {
            return err(
                "shear.segment",
                format!(
                    "{} segments: at most {MAX_SEGMENTS}; split the run (resume with another \
                     case) or use a sweep",
                    self.segment.len()
                ),
            );
        }
        let start = self.start;
        if !(start.is_finite() && start >= 0.0) {
            return err(
                "shear.start",
                format!("{start} is not allowed: give the schedule's start [ns] >= 0"),
            );
        }
        let segments = self
            .segment
            .iter()
            .enumerate()
            .map(|(i, s)| s.spec().segment(&format!("shear.segment[{i}]")))
            .collect::<Result<Vec<Segment>, ModelError>>()?;
        Ok(ShearProtocol::Schedule(
            Schedule::new(&segments, start).expect("at most MAX_SEGMENTS"),
        ))
    }
}

/// `protocol = "creep"`: stress control, sigma0 for `duration`, then 0 for `recovery`
/// ([`crate::shear::Creep`]).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct CreepShear {
    /// sigma0 [amu nm^-1 ns^-2].
    pub stress: f64,
    /// [ns].
    pub duration: f64,
    /// [ns] at sigma = 0 after the creep (default 0: none).
    #[cfg_attr(feature = "serde", serde(default))]
    pub recovery: f64,
    /// [ns] (default 0).
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: f64,
    /// |gamma_dot| cap [1/ns] (default 2 |sigma0|/mu).
    #[cfg_attr(feature = "serde", serde(default))]
    pub rate_cap: Option<f64>,
    /// Regime I's controller time [ns] (default rho L3^2/(4 pi^2 mu)).
    #[cfg_attr(feature = "serde", serde(default))]
    pub response_time: Option<f64>,
    #[cfg_attr(feature = "serde", serde(default = "x1"))]
    pub flow: String,
    #[cfg_attr(feature = "serde", serde(default = "x3"))]
    pub gradient: String,
}

impl ShearSpecification for CreepShear {
    fn protocol(&self) -> Result<ShearProtocol, ModelError> {
        directions(&self.flow, &self.gradient)?;
        Ok(ShearProtocol::Creep(crate::shear::Creep {
            stress: self.stress,
            duration: self.duration,
            recovery: self.recovery,
            start: self.start,
            rate_cap: self.rate_cap,
            response_time: self.response_time,
        }))
    }
}

/// `protocol = "function"`: the strain and rate of functions a front end gives the
/// simulation (`Simulation::set_strain_function`; Python's `selm.FunctionShear`), bounded by
/// `max_rate`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct FunctionShear {
    /// The largest |gamma_dot| [1/ns] the function reaches.
    pub max_rate: f64,
    /// [ns] (default 0): at rest before.
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: f64,
    #[cfg_attr(feature = "serde", serde(default = "x1"))]
    pub flow: String,
    #[cfg_attr(feature = "serde", serde(default = "x3"))]
    pub gradient: String,
}

impl ShearSpecification for FunctionShear {
    fn protocol(&self) -> Result<ShearProtocol, ModelError> {
        directions(&self.flow, &self.gradient)?;
        Ok(ShearProtocol::Function {
            max_rate: self.max_rate,
            start: self.start,
        })
    }
}

tagged! {
    /// The Lees-Edwards protocol of the frame (`[shear]`, `protocol = ...`).
    pub enum ShearSpec: ShearSpecification, tag "protocol", what "shear protocol" {
        None = "none" => NoShear,
        Steady = "steady" => SteadyShear,
        Oscillatory = "oscillatory" => OscillatoryShear,
        Schedule = "schedule" => ScheduleShear,
        Creep = "creep" => CreepShear,
        Function = "function" => FunctionShear,
    }
}
