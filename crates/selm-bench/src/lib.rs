//! Criterion benchmarks of selm-core (benches/): `stages` times each stage of a step in
//! isolation (spreading, interpolation, the Stokes solve, the noise), `fene_accuracy` the
//! schemes' accuracy against cost on FENE dimers. A crate of its own, outside the default
//! members, so that `cargo test` compiles neither criterion nor what it asks of shared
//! crates. The whole-step benchmarks against the FFT floor are `selm bench`.
