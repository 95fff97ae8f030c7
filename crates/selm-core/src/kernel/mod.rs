//! Immersed-boundary kernels (paper App. C, eqs. C.1-C.2). A kernel is a 1-D function phi(r)
//! of the distance in mesh units with a support of `W` nodes; the 3-D weight is the tensor
//! product evaluated in sheared-frame coordinates q (PHYSICS-NOTES sec. 2):
//! w_m(X) = prod_i phi(Q_i/dx - m_i) / dx^3.
//!
//! A kernel states its width (the const parameter of [`Kernel`]), its weights and the moment
//! conditions it satisfies ([`Kernel::MOMENTS`]). Everything the width limits follows from
//! it: the coupling's stencils and row index, the smallest mesh, the face cells per step
//! under shear and the default step guard ([`KernelKind::width`]).
//!
//! Adding a kernel: a file beside `peskin4.rs` with a type implementing [`Kernel`] (its
//! weights, moments and measured facts), and one line in the `kernels!` registry below (its
//! case name and type).

mod bkp6;
mod es;
mod peskin3;
mod peskin4;

pub use bkp6::Bkp6;
pub use es::Es;
pub use peskin3::Peskin3;
pub use peskin4::Peskin4;

/// A condition sum over the W nodes of a kernel's weights that holds at every offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Moment {
    /// sum_j phi(r - j) = 1 (the total force is spread, eq. 3.5).
    Sum,
    /// sum_j (r - j) phi(r - j) = 0 (no spurious torque; linear fields interpolated exactly).
    First,
    /// sum_j (r - j)^2 phi(r - j) = c.
    Second(f64),
    /// sum_j (r - j)^3 phi(r - j) = 0.
    Third,
    /// sum_j phi(r - j)^2 = c (the self-interaction does not depend on the offset).
    SquareSum(f64),
    /// the sums over even and over odd j are equal (1/2 each: no odd-even decoupling).
    EvenOdd,
}

impl Moment {
    pub fn describe(&self) -> String {
        match self {
            Moment::Sum => "sum phi = 1".into(),
            Moment::First => "sum r phi = 0".into(),
            Moment::Second(c) => format!("sum r^2 phi = {c}"),
            Moment::Third => "sum r^3 phi = 0".into(),
            Moment::SquareSum(c) => format!("sum phi^2 = {c}"),
            Moment::EvenOdd => "even sum = odd sum".into(),
        }
    }
}

/// A 1-D immersed-boundary kernel with a support of `W` mesh nodes.
pub trait Kernel<const W: usize>: Copy + Default + Send + Sync + 'static {
    /// Nodes per axis that a particle touches.
    const WIDTH: usize = W;
    /// The moment conditions the weights satisfy at every offset.
    const MOMENTS: &'static [Moment];
    /// R_h / dx: the hydrodynamic radius of the kernel's cell-averaged self mobility on the
    /// infinite domain, from the Hasimoto fit over N = 16..64 of docs/physics.md's kernel
    /// table (`kernel_table`, tier 2, checks it against the fit to 5e-4).
    const HYDRODYNAMIC_RADIUS: f64;
    /// The largest (max - min)/mean of tr H over positions in a cell at N = 32 that
    /// `selm validate` accepts (the kernel's translation invariance, measured).
    const SELF_MOBILITY_VARIATION: f64;
    /// phi(r), r in mesh units.
    fn phi(r: f64) -> f64;
    /// The first node a particle at t (mesh units) touches, and the weights of the nodes
    /// first .. first + W - 1. Even widths: first = floor(t) - (W/2 - 1); odd widths: the
    /// nodes are centred on the nearest node.
    #[inline]
    fn stencil(t: f64) -> (i64, [f64; W]) {
        stencil_of(t, Self::phi)
    }
}

/// The first node a particle at t touches and `phi` of the distances to the W nodes from
/// it (the layout of [`Kernel::stencil`]).
#[inline]
pub(crate) fn stencil_of<const W: usize>(t: f64, phi: impl Fn(f64) -> f64) -> (i64, [f64; W]) {
    let (c, back) = if W.is_multiple_of(2) {
        (t.floor(), (W / 2 - 1) as f64)
    } else {
        ((t + 0.5).floor(), ((W - 1) / 2) as f64)
    };
    let frac = t - c;
    (
        c as i64 - back as i64,
        std::array::from_fn(|k| phi(frac + back - k as f64)),
    )
}

/// Largest error of each of the kernel's moment conditions over `samples` offsets of a
/// particle within a cell.
pub fn moment_errors<K: Kernel<W>, const W: usize>(samples: usize) -> Vec<(Moment, f64)> {
    K::MOMENTS
        .iter()
        .map(|m| {
            let mut err = 0.0f64;
            for i in 0..samples {
                let t = (i as f64 + 0.5) / samples as f64;
                let (first, w) = K::stencil(t);
                let r = |k: usize| t - (first + k as i64) as f64;
                let v = match m {
                    Moment::Sum => w.iter().sum::<f64>() - 1.0,
                    Moment::First => (0..W).map(|k| r(k) * w[k]).sum(),
                    Moment::Second(c) => (0..W).map(|k| r(k) * r(k) * w[k]).sum::<f64>() - c,
                    Moment::Third => (0..W).map(|k| r(k) * r(k) * r(k) * w[k]).sum(),
                    Moment::SquareSum(c) => w.iter().map(|x| x * x).sum::<f64>() - c,
                    Moment::EvenOdd => (0..W)
                        .map(|k| {
                            // parity of the node index, not of k
                            if (first + k as i64).rem_euclid(2) == 0 {
                                w[k]
                            } else {
                                -w[k]
                            }
                        })
                        .sum(),
                };
                err = err.max(v.abs());
            }
            (*m, err)
        })
        .collect()
}

/// Code generic over the kernel, run for the kernel a [`KernelKind`] names (see
/// [`KernelKind::visit`]).
pub trait KernelVisitor {
    type Output;
    fn visit<K: Kernel<W>, const W: usize>(self) -> Self::Output;
}

macro_rules! kernels {
    ($($(#[$doc:meta])* $variant:ident = $name:literal => $ty:ty),+ $(,)?) => {
        /// The kernels a case can name (`mesh.kernel`).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        pub enum KernelKind {
            $($(#[$doc])* #[cfg_attr(feature = "serde", serde(rename = $name))] $variant,)+
        }

        impl KernelKind {
            /// Every registered kernel.
            pub const ALL: &'static [KernelKind] = &[$(KernelKind::$variant),+];

            /// The name in case files.
            pub fn name(self) -> &'static str {
                match self {
                    $(KernelKind::$variant => $name,)+
                }
            }

            /// Runs `v` with the kernel's type.
            pub fn visit<V: KernelVisitor>(self, v: V) -> V::Output {
                match self {
                    $(KernelKind::$variant => v.visit::<$ty, _>(),)+
                }
            }
        }
    };
}

kernels! {
    /// Peskin's 4-point function (the default).
    #[default]
    Peskin4 = "peskin4" => Peskin4,
    /// Roma, Peskin and Berger's 3-point function.
    Peskin3 = "peskin3" => Peskin3,
    /// Bao, Kaye and Peskin's C^3 6-point function.
    Bkp6 = "bkp6" => Bkp6,
    /// The exponential of semicircle, 4 nodes (beta = 1.785 w).
    Es4 = "es4" => Es<4>,
    /// The exponential of semicircle, 5 nodes (beta = 1.886 w).
    Es5 = "es5" => Es<5>,
    /// The exponential of semicircle, 6 nodes (beta = 1.714 w).
    Es6 = "es6" => Es<6>,
}

impl KernelKind {
    /// R_h / dx of the kernel ([`Kernel::HYDRODYNAMIC_RADIUS`]).
    pub fn hydrodynamic_radius(self) -> f64 {
        struct Radius;
        impl KernelVisitor for Radius {
            type Output = f64;
            fn visit<K: Kernel<W>, const W: usize>(self) -> f64 {
                K::HYDRODYNAMIC_RADIUS
            }
        }
        self.visit(Radius)
    }

    /// The self-mobility variation `selm validate` accepts
    /// ([`Kernel::SELF_MOBILITY_VARIATION`]).
    pub fn self_mobility_variation(self) -> f64 {
        struct Variation;
        impl KernelVisitor for Variation {
            type Output = f64;
            fn visit<K: Kernel<W>, const W: usize>(self) -> f64 {
                K::SELF_MOBILITY_VARIATION
            }
        }
        self.visit(Variation)
    }

    /// The kernel of a case-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// Nodes per axis a particle touches: the smallest mesh has this many per axis, the
    /// sheared face may move at most this many cells per step, and a particle moving this
    /// many dx in one step has left its own footprint (the default `guards.step_stop`).
    pub fn width(self) -> usize {
        struct Width;
        impl KernelVisitor for Width {
            type Output = usize;
            fn visit<K: Kernel<W>, const W: usize>(self) -> usize {
                W
            }
        }
        self.visit(Width)
    }

    /// The moment conditions of the kernel and their largest error over `samples` offsets.
    pub fn moment_errors(self, samples: usize) -> Vec<(Moment, f64)> {
        struct Errors(usize);
        impl KernelVisitor for Errors {
            type Output = Vec<(Moment, f64)>;
            fn visit<K: Kernel<W>, const W: usize>(self) -> Self::Output {
                moment_errors::<K, W>(self.0)
            }
        }
        self.visit(Errors(samples))
    }
}

impl std::str::FromStr for KernelKind {
    type Err = String;
    /// A kernel by its case-file name; the error lists the registered names.
    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name).ok_or_else(|| {
            let names: Vec<String> = Self::ALL
                .iter()
                .map(|k| format!("{:?}", k.name()))
                .collect();
            format!("\"{name}\" is not known; use one of {}", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_meets_its_moment_conditions_to_round_off() {
        for k in KernelKind::ALL {
            for (m, e) in k.moment_errors(1000) {
                assert!(e < 1e-14, "{}: {}: {e}", k.name(), m.describe());
            }
            assert_eq!(KernelKind::from_name(k.name()), Some(*k));
        }
        assert_eq!(KernelKind::from_name("peskin6"), None);
    }

    /// A kernel that states a condition it does not meet is caught: the check can fail.
    #[test]
    fn a_false_moment_claim_is_detected() {
        #[derive(Clone, Copy, Default)]
        struct Hat;
        impl Kernel<2> for Hat {
            const HYDRODYNAMIC_RADIUS: f64 = 1.0;
            const SELF_MOBILITY_VARIATION: f64 = 0.1;
            const MOMENTS: &'static [Moment] =
                &[Moment::Sum, Moment::First, Moment::SquareSum(0.375)];
            fn phi(r: f64) -> f64 {
                (1.0 - r.abs()).max(0.0)
            }
        }
        let e = moment_errors::<Hat, 2>(100);
        assert!(e[0].1 < 1e-15 && e[1].1 < 1e-15, "{e:?}");
        assert!(e[2].1 > 0.1, "{e:?}");
    }
}
