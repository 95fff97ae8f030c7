//! The periodic Eulerian mesh: node layout (`grid`) and the real-to-complex 3-D FFT plans
//! that diagonalise every translation-invariant operator on it (`fft`).

pub mod fft;
pub mod grid;

pub use fft::Fft3;
pub use grid::Grid;
