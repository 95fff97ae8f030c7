//! `selm mobility`: the mobility H through the same spread/solve/interpolate path as the
//! integrator (PHYSICS-NOTES sec. 2 conventions: nodes at q = m dx, x = phi(q)).

use anyhow::{bail, Context, Result};
use selm_core::{Cell, Grid, QuasiSteady, ShearFrame};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh nodes per axis, N1,N2,N3.
    #[arg(long, value_name = "N1,N2,N3")]
    cells: String,
    /// Mesh spacing [nm].
    #[arg(long)]
    dx: f64,
    /// Viscosity [amu nm^-1 ns^-1].
    #[arg(long)]
    viscosity: f64,
    /// Total strain s of the sheared frame; |s| > 1/2 is remapped to the frame strain in
    /// [-c/2, c/2] (c = N1/N3, which must then be whole), as a run would.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    strain: f64,
    /// A particle position x,y,z [nm] (repeat for each particle).
    #[arg(
        long = "at",
        value_name = "X,Y,Z",
        allow_hyphen_values = true,
        required = true
    )]
    at: Vec<String>,
    /// One JSON object with key "mobility" instead of a table.
    #[arg(long)]
    json: bool,
}

fn floats(s: &str, what: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: '{v}' in '{s}' is not a number"))
        })
        .collect()
}

pub fn run(a: &Args) -> Result<ExitCode> {
    let cells: Vec<usize> = a
        .cells
        .split(',')
        .map(|v| {
            v.trim().parse::<usize>().with_context(|| {
                format!("--cells: '{v}' is not a whole number (write e.g. 16,16,16)")
            })
        })
        .collect::<Result<_>>()?;
    if cells.len() != 3 {
        bail!("--cells: give three sizes N1,N2,N3, not {}", a.cells);
    }
    if let Some(n) = cells.iter().find(|&&n| n < 4) {
        bail!("--cells: {n} is too small; the 4-point kernel needs at least 4 nodes per axis");
    }
    if !(a.dx.is_finite() && a.dx > 0.0) {
        bail!("--dx: {} must be a finite number > 0", a.dx);
    }
    if !(a.viscosity.is_finite() && a.viscosity > 0.0) {
        bail!("--viscosity: {} must be a finite number > 0", a.viscosity);
    }
    if !a.strain.is_finite() {
        bail!("--strain: {} must be a finite number", a.strain);
    }
    let mut pos = Vec::new();
    for s in &a.at {
        let v = floats(s, "--at")?;
        if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
            bail!("--at: '{s}' must be three finite numbers x,y,z");
        }
        pos.push([v[0], v[1], v[2]]);
    }
    let grid = Grid::new([cells[0], cells[1], cells[2]], a.dx);
    let mut frame_strain = a.strain;
    if a.strain.abs() > 0.5 {
        let Some(mut frame) = ShearFrame::new(grid) else {
            bail!(
                "--strain: {} needs a remap, which needs N1 a multiple of N3 (got --cells {}); \
                 give |strain| <= 1/2 or such a mesh",
                a.strain,
                a.cells
            );
        };
        frame.update(a.strain);
        frame_strain = frame.frame_strain(a.strain);
    }
    let cell = Cell::new(grid.lengths(), frame_strain);
    let mut qs = QuasiSteady::new(grid, a.viscosity);
    let h = qs.mobility_matrix(&pos, &cell);
    if a.json {
        let v = serde_json::json!({
            "mobility": h,
            "cells": cells,
            "dx": a.dx,
            "viscosity": a.viscosity,
            "strain": a.strain,
            "frame_strain": frame_strain,
            "positions": pos,
        });
        println!("{v}");
    } else {
        println!(
            "# mobility H [nm ns^-1 per amu nm ns^-2], {}x{} (row 3i+a: particle i, component a)",
            h.len(),
            h.len()
        );
        for row in &h {
            let line: Vec<String> = row.iter().map(|v| format!("{v:>14.6e}")).collect();
            println!("{}", line.join(" "));
        }
    }
    Ok(ExitCode::SUCCESS)
}
