//! Node layout of the periodic mesh (PHYSICS-NOTES sec. 2): N1 x N2 x N3 nodes at q = m dx,
//! stored with m1 fastest (`index = m1 + N1 (m2 + N2 m3)`, the VTK ImageData order). The
//! half-complex spectrum keeps n1 in 0..=N1/2 and is stored the same way with N1/2+1 in
//! place of N1.

/// The mesh: node counts per axis and the spacing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Nodes per axis.
    pub n: [usize; 3],
    /// Mesh spacing dx [nm].
    pub dx: f64,
}

impl Grid {
    pub fn new(n: [usize; 3], dx: f64) -> Self {
        Grid { n, dx }
    }
    /// Total number of nodes.
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Cell lengths L_i = N_i dx.
    pub fn lengths(&self) -> [f64; 3] {
        [
            self.n[0] as f64 * self.dx,
            self.n[1] as f64 * self.dx,
            self.n[2] as f64 * self.dx,
        ]
    }
    /// Volume of one mesh cell, dx^3.
    pub fn cell_volume(&self) -> f64 {
        self.dx * self.dx * self.dx
    }
    /// Number of stored complex modes along axis 1 (N1/2 + 1).
    pub fn n1_half(&self) -> usize {
        self.n[0] / 2 + 1
    }
    /// Number of stored complex modes.
    pub fn spectrum_len(&self) -> usize {
        self.n1_half() * self.n[1] * self.n[2]
    }
    /// Flat index of node m.
    #[inline]
    pub fn index(&self, m: [usize; 3]) -> usize {
        m[0] + self.n[0] * (m[1] + self.n[1] * m[2])
    }
}

/// Signed wavenumber of stored index `k` on an axis of `n` points (first Brillouin zone;
/// the Nyquist index n/2 maps to -n/2).
#[inline]
pub fn signed_wavenumber(k: usize, n: usize) -> i64 {
    if 2 * k >= n {
        k as i64 - n as i64
    } else {
        k as i64
    }
}
