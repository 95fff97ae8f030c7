//! The LAOS table of an oscillatory segment in the format the sequence-of-physical-processes
//! tools read (SPP, Rogers; SPPplus, MITlaos' raw input): one record per line, tab-separated,
//! no header, the columns time [ns], strain, strain rate [1/ns], shear stress s13
//! [amu nm^-1 ns^-2] (the microstructure's, as stress.csv's total_xz), in time order.

use anyhow::Result;
use std::path::Path;

/// Writes the rows (time, strain, rate, stress) to `path` atomically.
pub fn write_spp_table(path: &Path, rows: &[[f64; 4]]) -> Result<()> {
    let mut text = String::with_capacity(rows.len() * 72);
    for r in rows {
        text.push_str(&format!(
            "{:.10e}\t{:.15e}\t{:.10e}\t{:.10e}\n",
            r[0], r[1], r[2], r[3]
        ));
    }
    crate::atomic::write_atomic(path, text.as_bytes())
}
