//! Per-step checks that cost almost nothing (they ride on passes the step makes anyway, or
//! one pass over the bonds with a maximum extension): thresholds for warnings, and for a
//! clean stop.

use crate::kernel::KernelKind;

/// The guard thresholds (`[guards]` of a case).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guards {
    /// Warn when a particle's displacement in one step (without the background flow)
    /// exceeds this fraction of dx.
    pub step_warn: f64,
    /// Stop when it exceeds this fraction of dx (the scheme has lost the particle's
    /// coupling to its own mesh footprint: by default the kernel's width).
    pub step_stop: f64,
    /// Warn when a bond with a maximum extension (FENE) exceeds this fraction of it.
    pub fene_warn: f64,
    /// Warn when the potential energy changes in one step by more than this many k_B T per
    /// particle.
    pub energy_jump_warn: f64,
}

impl Default for Guards {
    /// The defaults for the default kernel.
    fn default() -> Self {
        Guards::for_kernel(KernelKind::default())
    }
}

impl Guards {
    /// The defaults with a kernel of this width: a step of a whole kernel width stops.
    pub fn for_kernel(kernel: KernelKind) -> Self {
        Guards {
            step_warn: 0.5,
            step_stop: kernel.width() as f64,
            fene_warn: 0.95,
            energy_jump_warn: 10.0,
        }
    }

    /// Checks the thresholds: (key path, value, reason) of the first one out of range.
    pub fn check(&self) -> Result<(), (&'static str, f64, String)> {
        for (field, v) in [
            ("guards.step_warn", self.step_warn),
            ("guards.step_stop", self.step_stop),
            ("guards.fene_warn", self.fene_warn),
            ("guards.energy_jump_warn", self.energy_jump_warn),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err((
                    field,
                    v,
                    "must be a number > 0 (inf switches the check off)".into(),
                ));
            }
        }
        if self.step_stop < self.step_warn {
            return Err((
                "guards.step_stop",
                self.step_stop,
                format!("must be >= guards.step_warn = {}", self.step_warn),
            ));
        }
        Ok(())
    }
}

/// Which guard fired.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GuardKind {
    /// A particle moved more than `step_warn` dx in one step.
    Step,
    /// A bond came within `fene_warn` of its maximum extension.
    Fene,
    /// The energy jumped by more than `energy_jump_warn` k_B T per particle.
    Energy,
    /// Stress control asked for a rate past `shear.rate_cap`.
    RateCap,
}

impl GuardKind {
    pub const ALL: [GuardKind; 4] = [
        GuardKind::Step,
        GuardKind::Fene,
        GuardKind::Energy,
        GuardKind::RateCap,
    ];
    /// The name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            GuardKind::Step => "step",
            GuardKind::Fene => "fene",
            GuardKind::Energy => "energy",
            GuardKind::RateCap => "rate_cap",
        }
    }
}
