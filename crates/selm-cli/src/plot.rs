//! Plots written by selm itself: PNG (pure-Rust encoder) and SVG through plotters, with text
//! drawn by ab_glyph from the embedded DejaVu Sans (assets/fonts, Bitstream Vera license),
//! so no system font library is needed. Labelled axes with units, log axes on request, error
//! bars, legends.

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // the embedded font is valid; a failure here would only lose the text
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One curve: (x, y, standard error of y) points and its legend label. Data are drawn with
/// markers and error bars; a model curve (`markers: false`) as a plain line.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
    pub markers: bool,
}

impl Series {
    pub fn data(label: impl Into<String>, points: Vec<(f64, f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            markers: true,
        }
    }
    /// A model curve y = f(x) sampled at `xs`.
    pub fn model(label: impl Into<String>, xs: &[f64], f: impl Fn(f64) -> f64) -> Self {
        Series {
            label: label.into(),
            points: xs.iter().map(|&x| (x, f(x), 0.0)).collect(),
            markers: false,
        }
    }
}

/// `n` points from `lo` to `hi`, evenly spaced (on a log scale with `log`).
pub fn grid(lo: f64, hi: f64, n: usize, log: bool) -> Vec<f64> {
    let n = n.max(2);
    (0..n)
        .map(|i| {
            let f = i as f64 / (n - 1) as f64;
            if log {
                (lo.ln() + f * (hi.ln() - lo.ln())).exp()
            } else {
                lo + f * (hi - lo)
            }
        })
        .collect()
}

/// A figure: title, axis labels (with units), log axes.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
}

/// The unit of a case key or result name, for axis labels.
pub fn unit(name: &str) -> &'static str {
    match name {
        "shear.rate" => "1/ns",
        "shear.omega" => "rad/ns",
        "shear.amplitude" => "1",
        "integrator.dt" | "time" => "ns",
        "eta_p" => "amu nm^-1 ns^-1",
        "psi_1" => "amu nm^-1",
        "storage_modulus" | "loss_modulus" | "sigma_xz" => "amu nm^-1 ns^-2",
        "extension_xx" | "extension_xz" | "extension_trace" => "nm^2",
        "energy_per_particle_kT" => "kT",
        "broken_tuples" => "count",
        _ => "",
    }
}

/// Axis label "name [unit]".
pub fn label(name: &str) -> String {
    match unit(name) {
        "" => name.to_string(),
        u => format!("{name} [{u}]"),
    }
}

fn range(v: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && (!log || *x > 0.0)) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else if hi > lo {
        let pad = 0.08 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (
            lo - 0.5 * lo.abs().max(1e-300),
            hi + 0.5 * hi.abs().max(1e-300),
        )
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    fig: &Figure,
    series: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| {
        s.points
            .iter()
            .flat_map(|p| [p.1 - p.2.max(0.0), p.1 + p.2.max(0.0)])
    });
    let (x0, x1) = range(xs, fig.log_x);
    let (y0, y1) = range(ys, fig.log_y);
    let mut cb = ChartBuilder::on(&root);
    cb.caption(&fig.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(80);
    let colors = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(&fig.x_label)
                .y_desc(&fig.y_label)
                .x_labels(8)
                .y_labels(8)
                .x_label_formatter(&|v| compact(*v))
                .y_label_formatter(&|v| compact(*v))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
            for (k, s) in series.iter().enumerate() {
                let c = colors[k % colors.len()];
                let pts: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|p| (p.0, p.1))
                    .collect();
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(|e| anyhow!("plot: {e}"))?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                if !s.markers {
                    continue;
                }
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                    .map_err(|e| anyhow!("plot: {e}"))?;
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .filter(|p| {
                                p.0.is_finite() && p.1.is_finite() && p.2.is_finite() && p.2 > 0.0
                            })
                            .map(|p| {
                                ErrorBar::new_vertical(
                                    p.0,
                                    p.1 - p.2,
                                    p.1,
                                    p.1 + p.2,
                                    c.stroke_width(1),
                                    8,
                                )
                            }),
                    )
                    .map_err(|e| anyhow!("plot: {e}"))?;
            }
            chart
                .configure_series_labels()
                .position(legend_corner(series, (x0, x1), (y0, y1), fig))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
        }};
    }
    match (fig.log_x, fig.log_y) {
        (false, false) => body!(cb
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| anyhow!("plot: {e}"))?),
        (true, false) => body!(cb
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(|e| anyhow!("plot: {e}"))?),
        (false, true) => body!(cb
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(|e| anyhow!("plot: {e}"))?),
        (true, true) => body!(cb
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| anyhow!("plot: {e}"))?),
    }
    root.present().map_err(|e| anyhow!("plot: {e}"))?;
    Ok(())
}

/// The corner of the plot whose region (40 % of the width, 30 % of the height) holds the
/// fewest points of the curves, so the legend hides as little as possible.
fn legend_corner(
    series: &[Series],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    fig: &Figure,
) -> SeriesLabelPosition {
    let frac = |v: f64, lo: f64, hi: f64, log: bool| {
        if log {
            (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        }
    };
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .filter(|p| (!fig.log_x || p.0 > 0.0) && (!fig.log_y || p.1 > 0.0))
        .map(|p| (frac(p.0, x0, x1, fig.log_x), frac(p.1, y0, y1, fig.log_y)))
        .collect();
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let count = |right: bool, upper: bool| {
        pts.iter()
            .filter(|(fx, fy)| {
                (if right { *fx > 0.6 } else { *fx < 0.4 })
                    && (if upper { *fy > 0.7 } else { *fy < 0.3 })
            })
            .count()
    };
    corners
        .iter()
        .min_by_key(|(_, r, u)| count(*r, *u))
        .map(|c| c.0.clone())
        .unwrap_or(SeriesLabelPosition::UpperRight)
}

/// A tick label with at most four significant digits.
fn compact(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let s = format!("{:.4}", v);
        let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
        // keep four significant digits for values below 1
        let digits = (-a.log10().floor()).max(0.0) as usize + 3;
        let t = format!("{v:.digits$}");
        let t = t.trim_end_matches('0').trim_end_matches('.').to_string();
        if t.len() < s.len() || a < 1.0 {
            t
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// Writes `stem.png` and `stem.svg`.
pub fn write(stem: &Path, fig: &Figure, series: &[Series]) -> Result<()> {
    register_font();
    // each drawn under a temporary name and renamed, so that two processes drawing the
    // same figure (sweep shards collecting at once) leave one whole file
    let png = stem.with_extension("png");
    let (w, h) = (900u32, 620u32);
    let mut rgb = vec![0u8; 3 * (w * h) as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        fig,
        series,
    )?;
    selm_io::atomic::write_atomic_with(&png, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut pixels = enc.write_header()?;
        pixels.write_image_data(&rgb)?;
        pixels.finish()?;
        Ok(())
    })?;
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, (900, 620)).into_drawing_area(),
        fig,
        series,
    )?;
    selm_io::atomic::write_atomic(&stem.with_extension("svg"), svg.as_bytes())
}

/// Whether values call for a log axis: all positive and spanning more than a decade.
pub fn wants_log(v: &[f64]) -> bool {
    let pos: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    !pos.is_empty()
        && pos.iter().all(|x| *x > 0.0)
        && pos.iter().cloned().fold(0.0, f64::max)
            > 10.0 * pos.iter().cloned().fold(f64::INFINITY, f64::min)
}
