//! Figures with plotters: PNG and SVG from the same code path, with the
//! bundled DejaVu Sans font (registered through ab_glyph, so figures look the
//! same on every machine), labelled axes with units, log axes where the
//! paper uses them and a colorbar on maps.
//!
//! A [`Figure`] is a grid of panels, each an [`XyPanel`] (points with error
//! bars and lines), a [`MapPanel`] (R-z cells and a colorbar) or an
//! [`ImagePanel`] (a rendered image and a colorbar). The
//! functions in [`figures`] build the paper's figures from diagnostic
//! results; [`save`] renders a figure to `.png` or `.svg`, atomically.

pub mod figures;
pub mod fluct;
pub mod turbulence;

use std::ops::Range;
use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::{Error, Result};
use crate::io::write_atomic;

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();
const FAMILY: &str = "sans-serif";

fn register_font() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType font compiled into the binary; a
        // failure would leave plotters without a font and fail the draw,
        // which reports it.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// One data series of an [`XyPanel`].
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// Points (x, y, error of y; error 0 draws no bar).
    pub points: Vec<(f64, f64, f64)>,
    /// Join the points with a line instead of drawing markers.
    pub line: bool,
    /// Colour index into the palette.
    pub colour: usize,
}

/// A dashed curve: the points joined in separate two-point strokes with a
/// gap after each (one legend entry, on the first stroke); give many points
/// for short dashes.
pub fn dashed(points: &[(f64, f64)], label: &str, colour: usize) -> Vec<Series> {
    points
        .windows(2)
        .step_by(2)
        .enumerate()
        .map(|(i, w)| Series {
            label: if i == 0 {
                label.to_string()
            } else {
                String::new()
            },
            points: w.iter().map(|&(x, y)| (x, y, 0.0)).collect(),
            line: true,
            colour,
        })
        .collect()
}

/// A panel of points and lines.
#[derive(Clone, Debug, PartialEq)]
pub struct XyPanel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label with units.
    pub x_desc: String,
    /// y-axis label with units.
    pub y_desc: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis (non-positive values are left out).
    pub log_y: bool,
    /// Draw the line y = 0.
    pub zero_line: bool,
    /// Vertical marker lines at these x.
    pub x_marks: Vec<f64>,
    /// Series.
    pub series: Vec<Series>,
}

impl XyPanel {
    /// A panel with linear axes, no zero line and no marks.
    pub fn linear(title: &str, x_desc: &str, y_desc: &str, series: Vec<Series>) -> XyPanel {
        XyPanel {
            title: title.to_string(),
            x_desc: x_desc.to_string(),
            y_desc: y_desc.to_string(),
            log_x: false,
            log_y: false,
            zero_line: false,
            x_marks: Vec::new(),
            series,
        }
    }
}

/// A panel of rectangular cells coloured by value, with a colorbar.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPanel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label with units.
    pub x_desc: String,
    /// y-axis label with units.
    pub y_desc: String,
    /// Colorbar label with units.
    pub bar_desc: String,
    /// Cells: x_lo, x_hi, y_lo, y_hi, value.
    pub cells: Vec<[f64; 5]>,
    /// Diverging colormap centred on 0 (blue negative, red positive)
    /// instead of viridis.
    pub diverging: bool,
}

/// A panel of a regular image (a rendering of the particles), with a
/// colorbar.
#[derive(Clone, Debug, PartialEq)]
pub struct ImagePanel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label with units.
    pub x_desc: String,
    /// y-axis label with units.
    pub y_desc: String,
    /// Colorbar label with units.
    pub bar_desc: String,
    /// `[x0, x1, y0, y1]` in axis units.
    pub extent: [f64; 4],
    /// Pixels along x.
    pub nx: usize,
    /// Pixels along y.
    pub ny: usize,
    /// Values row-major from the bottom row; non-finite ones are drawn
    /// white.
    pub values: Vec<f64>,
    /// Colour range (`None`: the finite values' span); values beyond it
    /// saturate.
    pub range: Option<(f64, f64)>,
}

/// A panel of a figure.
#[derive(Clone, Debug, PartialEq)]
pub enum Panel {
    /// Points and lines.
    Xy(XyPanel),
    /// A map.
    Map(MapPanel),
    /// An image.
    Image(ImagePanel),
}

/// A figure: panels on a grid of `rows` x `cols`, filled row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Panels.
    pub panels: Vec<Panel>,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Size in pixels.
    pub size: (u32, u32),
}

type DrawResult<DB, T = ()> =
    std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The chart of a colour map, on linear axes.
type MapChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// Renders `fig` to `path` (`.png` or `.svg`) through a temporary file.
pub fn save(path: &Path, fig: &Figure) -> Result<()> {
    register_font();
    let format = FigureFormat::of(path)?;
    let plot_err = |e: String| Error::format(path, format!("plot: {e}"));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| Error::Io { path: p, source }
    };
    match format {
        FigureFormat::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, fig.size).into_drawing_area();
                draw(&root, fig).map_err(|e| plot_err(e.to_string()))?;
                root.present().map_err(|e| plot_err(e.to_string()))?;
            }
            write_atomic(path, |tmp| std::fs::write(tmp, &text).map_err(io(tmp)))
        }
        FigureFormat::Png => write_atomic(path, |tmp| {
            // The bitmap encoder picks the format from the extension, so
            // render to `<tmp>.png` and move that to the temporary name.
            let png = tmp.with_extension("png");
            let res = {
                let root = BitMapBackend::new(&png, fig.size).into_drawing_area();
                draw(&root, fig)
                    .and_then(|()| root.present())
                    .map_err(|e| plot_err(e.to_string()))
            };
            let res = res.and_then(|()| std::fs::rename(&png, tmp).map_err(io(&png)));
            if res.is_err() {
                let _ = std::fs::remove_file(&png);
            }
            res
        }),
    }
}

/// The formats [`save`] draws a figure in, named by the extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureFormat {
    /// `.png`.
    Png,
    /// `.svg`.
    Svg,
}

impl FigureFormat {
    /// The format `path`'s extension names, so that a command can check its
    /// figure's name before any work.
    pub fn of(path: &Path) -> Result<Self> {
        match crate::io::extension(path).as_deref() {
            Some("png") => Ok(FigureFormat::Png),
            Some("svg") => Ok(FigureFormat::Svg),
            _ => Err(Error::OutputName {
                path: path.to_path_buf(),
                what: "figure",
                known: ".png or .svg",
            }),
        }
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let areas = root.split_evenly((fig.rows.max(1), fig.cols.max(1)));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        match panel {
            Panel::Xy(p) => draw_xy(area, p)?,
            Panel::Map(p) => draw_map(area, p)?,
            Panel::Image(p) => draw_image(area, p)?,
        }
    }
    Ok(())
}

/// Data range of a panel's series, padded; positive values only on log axes.
fn range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.ln(), hi.ln());
        let pad = ((b - a) * 0.05).max(0.05);
        ((a - pad).exp(), (b + pad).exp())
    } else {
        let pad = ((hi - lo) * 0.05)
            .max(hi.abs().max(lo.abs()) * 1e-3)
            .max(1e-300);
        (lo - pad, hi + pad)
    }
}

/// `p` with a linear y axis expressed in units of a power of ten when its
/// values are very small or very large (plotters finds no ticks on ranges
/// like 1e-20), the factor going into the axis label.
fn rescaled(p: &XyPanel) -> XyPanel {
    let mag = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1.abs() + q.2.abs()))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    if p.log_y || mag == 0.0 || (1e-3..1e4).contains(&mag) {
        return p.clone();
    }
    let k = mag.log10().floor() as i32;
    let f = 10f64.powi(-k);
    let mut q = p.clone();
    q.y_desc = format!("{} [×10^{k}]", p.y_desc);
    for s in &mut q.series {
        for pt in &mut s.points {
            pt.1 *= f;
            pt.2 *= f;
        }
    }
    q
}

fn draw_xy<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &XyPanel) -> DrawResult<DB> {
    let p = &rescaled(p);
    let xs = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
    let ys = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().flat_map(|q| [q.1 - q.2, q.1 + q.2]));
    let ys: Vec<f64> = if p.zero_line && !p.log_y {
        ys.chain([0.0]).collect()
    } else {
        ys.collect()
    };
    let (x0, x1) = range(xs, p.log_x);
    let (y0, y1) = range(ys.into_iter(), p.log_y);
    let log_x = || (x0..x1).log_scale().with_key_points(log_ticks(x0, x1));
    let log_y = || (y0..y1).log_scale().with_key_points(log_ticks(y0, y1));
    match (p.log_x, p.log_y) {
        (false, false) => xy_in(area, p, x0..x1, y0..y1, y0),
        (true, false) => xy_in(area, p, log_x(), y0..y1, y0),
        (false, true) => xy_in(area, p, x0..x1, log_y(), y0),
        (true, true) => xy_in(area, p, log_x(), log_y(), y0),
    }
}

/// Tick positions of a logarithmic axis over `[lo, hi]`: 1, 2, ..., 9 times
/// each power of ten when the range spans less than a decade, 1, 2, 5 up to
/// three decades, powers of ten beyond, so that every log axis is labelled.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let decades = (hi / lo).log10();
    let mantissas: &[f64] = if decades < 1.0 {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    } else if decades < 3.0 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0]
    };
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (k0..=k1)
        .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
        .filter(|v| (lo..=hi).contains(v))
        .collect()
}

fn xy_in<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    p: &XyPanel,
    x: X,
    y: Y,
    y_floor: f64,
) -> DrawResult<DB>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FAMILY, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x, y)?;
    let xr = chart.x_range();
    let yr = chart.y_range();
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .light_line_style(WHITE.mix(0.0))
        .x_label_formatter(&|v| tick(*v, xr.end - xr.start, p.log_x))
        .y_label_formatter(&|v| tick(*v, yr.end - yr.start, p.log_y))
        .draw()?;
    if p.zero_line {
        chart.draw_series(LineSeries::new(
            [(xr.start, 0.0), (xr.end, 0.0)],
            BLACK.mix(0.5).stroke_width(1),
        ))?;
    }
    for &xm in &p.x_marks {
        chart.draw_series(LineSeries::new(
            [(xm, yr.start), (xm, yr.end)],
            BLACK.mix(0.6).stroke_width(1),
        ))?;
    }
    let mut legend = false;
    for s in &p.series {
        let c = PALETTE[s.colour % PALETTE.len()];
        let pts: Vec<&(f64, f64, f64)> = s
            .points
            .iter()
            .filter(|q| q.0.is_finite() && q.1.is_finite() && (!p.log_y || q.1 > 0.0))
            .collect();
        let anno = if s.line {
            chart.draw_series(LineSeries::new(
                pts.iter().map(|q| (q.0, q.1)),
                c.stroke_width(2),
            ))?
        } else {
            chart.draw_series(pts.iter().filter(|q| q.2 > 0.0).map(|q| {
                let lo = if p.log_y {
                    (q.1 - q.2).max(y_floor)
                } else {
                    q.1 - q.2
                };
                ErrorBar::new_vertical(q.0, lo, q.1, q.1 + q.2, c.stroke_width(1), 4)
            }))?;
            chart.draw_series(pts.iter().map(|q| Circle::new((q.0, q.1), 3, c.filled())))?
        };
        if !s.label.is_empty() {
            legend = true;
            anno.label(s.label.as_str()).legend(move |(lx, ly)| {
                PathElement::new(vec![(lx, ly), (lx + 16, ly)], c.stroke_width(2))
            });
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.4))
            .position(legend_corner(p, &xr, &yr))
            .draw()?;
    }
    Ok(())
}

/// Where the legend of `p` goes: the corner whose box (the outer 40 % of
/// the width, 35 % of the height) holds the fewest of its points, upper
/// right first on a tie.
fn legend_corner(p: &XyPanel, xr: &Range<f64>, yr: &Range<f64>) -> SeriesLabelPosition {
    use SeriesLabelPosition::{LowerLeft, LowerRight, UpperLeft, UpperRight};
    let frac = |v: f64, r: &Range<f64>, log: bool| {
        let f = |v: f64| if log { v.ln() } else { v };
        (f(v) - f(r.start)) / (f(r.end) - f(r.start))
    };
    let points: Vec<(f64, f64)> = p
        .series
        .iter()
        .flat_map(|s| &s.points)
        .map(|q| (frac(q.0, xr, p.log_x), frac(q.1, yr, p.log_y)))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let count = |right: bool, upper: bool| {
        points
            .iter()
            .filter(|&&(x, y)| {
                (if right { x > 0.6 } else { x < 0.4 }) && (if upper { y > 0.65 } else { y < 0.35 })
            })
            .count()
    };
    [
        (UpperRight, count(true, true)),
        (UpperLeft, count(false, true)),
        (LowerRight, count(true, false)),
        (LowerLeft, count(false, false)),
    ]
    .into_iter()
    .min_by_key(|&(_, n)| n)
    .map_or(UpperRight, |(corner, _)| corner)
}

/// A tick label: plain decimals for moderate magnitudes, else scientific;
/// on a linear axis spanning `span`, rounding residue near 0 prints as 0.
fn tick(v: f64, span: f64, log: bool) -> String {
    let a = v.abs();
    if a == 0.0 || (!log && a < 1e-9 * span.abs()) {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.1e}")
    }
}

/// Colour of `t` in [0, 1]: viridis, or for diverging maps blue (0) ->
/// white (0.5) -> red (1).
fn colour(t: f64, diverging: bool) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    if diverging {
        let lerp = |a: (f64, f64, f64), b: (f64, f64, f64), u: f64| {
            RGBColor(
                (a.0 + (b.0 - a.0) * u) as u8,
                (a.1 + (b.1 - a.1) * u) as u8,
                (a.2 + (b.2 - a.2) * u) as u8,
            )
        };
        let (blue, white, red) = (
            (59.0, 76.0, 192.0),
            (247.0, 247.0, 247.0),
            (180.0, 4.0, 38.0),
        );
        if t < 0.5 {
            lerp(blue, white, t * 2.0)
        } else {
            lerp(white, red, (t - 0.5) * 2.0)
        }
    } else {
        ViridisRGB::get_color(t)
    }
}

fn draw_map<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &MapPanel) -> DrawResult<DB> {
    let (w, _) = area.dim_in_pixel();
    let (main, bar) = area.split_horizontally(w.saturating_sub(130));
    let vals = p.cells.iter().map(|c| c[4]);
    let (vmin, vmax) = if p.diverging {
        // Symmetric about 0 at the 98th percentile of |value|, so a few
        // noisy cells do not wash out the flow pattern (beyond it colours
        // saturate).
        let mut mags: Vec<f64> = vals.map(f64::abs).filter(|v| v.is_finite()).collect();
        mags.sort_by(f64::total_cmp);
        let m = mags
            .get(((mags.len() as f64 * 0.98) as usize).min(mags.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
            .max(1e-300);
        (-m, m)
    } else {
        let (a, b) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if a < b { (a, b) } else { (a - 0.5, a + 0.5) }
    };
    let x = range(p.cells.iter().flat_map(|c| [c[0], c[1]]), false);
    let y = range(p.cells.iter().flat_map(|c| [c[2], c[3]]), false);
    let mut chart = map_axes(&main, &p.title, x.0..x.1, y.0..y.1, &p.x_desc, &p.y_desc)?;
    chart.draw_series(p.cells.iter().map(|c| {
        let t = (c[4] - vmin) / (vmax - vmin);
        Rectangle::new(
            [(c[0], c[2]), (c[1], c[3])],
            colour(t, p.diverging).filled(),
        )
    }))?;
    colorbar(&bar, (vmin, vmax), &p.bar_desc, p.diverging)
}

/// The axes of a colour map (cells or an image) in `main`: `title` above,
/// the ranges `x` and `y` labelled `x_desc` and `y_desc`, and no grid lines
/// across the colours.
fn map_axes<'a, DB: DrawingBackend>(
    main: &'a DrawingArea<DB, Shift>,
    title: &str,
    x: Range<f64>,
    y: Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> DrawResult<DB, MapChart<'a, DB>> {
    let mut chart = ChartBuilder::on(main)
        .caption(title, (FAMILY, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .draw()?;
    Ok(chart)
}

/// The colorbar of a map in `bar`: the colours from `vmin` (bottom) to
/// `vmax`, five ticks, and the description (with a power of ten when the
/// values are very small or large) rotated beside them.
fn colorbar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    (vmin, vmax): (f64, f64),
    bar_desc: &str,
    diverging: bool,
) -> DrawResult<DB> {
    // Label the colorbar in units of a power of ten, so tiny or huge values
    // get readable ticks.
    let mag = vmin.abs().max(vmax.abs());
    let k = if mag > 0.0 {
        mag.log10().floor() as i32
    } else {
        0
    };
    let scale = 10f64.powi(k);
    let desc = if k == 0 {
        bar_desc.to_string()
    } else {
        format!("{bar_desc} [×10^{k}]")
    };
    // Drawn by hand in pixels: a column of colours, ticks on its right and
    // the rotated description beyond them.
    let (_, h) = bar.dim_in_pixel();
    let (top, bottom) = (40i32, h as i32 - 57);
    let (x0, x1) = (10i32, 32i32);
    let steps = 100;
    for i in 0..steps {
        let t = i as f64 / steps as f64;
        let ya = bottom - ((bottom - top) as f64 * t) as i32;
        let yb = bottom - ((bottom - top) as f64 * (t + 1.0 / steps as f64)) as i32;
        bar.draw(&Rectangle::new(
            [(x0, yb), (x1, ya)],
            colour(t + 0.5 / steps as f64, diverging).filled(),
        ))?;
    }
    bar.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))?;
    let label = (FAMILY, 12).into_font().color(&BLACK);
    for k in 0..=4 {
        let t = k as f64 / 4.0;
        let y = bottom - ((bottom - top) as f64 * t) as i32;
        let v = (vmin + (vmax - vmin) * t) / scale;
        bar.draw(&PathElement::new(vec![(x1, y), (x1 + 4, y)], BLACK))?;
        bar.draw(&Text::new(
            format!("{v:.2}"),
            (x1 + 7, y - 6),
            label.clone(),
        ))?;
    }
    let rotated = (FAMILY, 14)
        .into_font()
        .transform(FontTransform::Rotate90)
        .color(&BLACK);
    bar.draw(&Text::new(desc, (x1 + 75, top), rotated))?;
    Ok(())
}

/// The colour range of an image: its `range`, or the finite values' span.
fn image_range(p: &ImagePanel) -> (f64, f64) {
    let (a, b) = p.range.unwrap_or_else(|| {
        p.values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            })
    });
    if !(a.is_finite() && b.is_finite()) {
        (0.0, 1.0)
    } else if a < b {
        (a, b)
    } else {
        (a - 0.5, a + 0.5)
    }
}

fn draw_image<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &ImagePanel) -> DrawResult<DB> {
    let (w, _) = area.dim_in_pixel();
    let (main, bar) = area.split_horizontally(w.saturating_sub(130));
    let (vmin, vmax) = image_range(p);
    let [x0, x1, y0, y1] = p.extent;
    let chart = map_axes(&main, &p.title, x0..x1, y0..y1, &p.x_desc, &p.y_desc)?;
    // The image resampled (nearest pixel) to the plotting area and blitted
    // in one piece; non-finite pixels stay white.
    let plot = chart.plotting_area();
    let (pw, ph) = plot.dim_in_pixel();
    let (nx, ny) = (p.nx.max(1), p.ny.max(1));
    let mut buf = vec![255u8; pw as usize * ph as usize * 3];
    for py in 0..ph as usize {
        let j = ny - 1 - (py * ny / ph as usize).min(ny - 1);
        for px in 0..pw as usize {
            let i = (px * nx / pw as usize).min(nx - 1);
            let v = p.values.get(j * nx + i).copied().unwrap_or(f64::NAN);
            if v.is_finite() {
                let c = colour((v - vmin) / (vmax - vmin), false);
                let k = (py * pw as usize + px) * 3;
                buf[k..k + 3].copy_from_slice(&[c.0, c.1, c.2]);
            }
        }
    }
    if let Some(img) = BitMapElement::with_owned_buffer((x0, y1), (pw, ph), buf) {
        plot.draw(&img)?;
    }
    colorbar(&bar, (vmin, vmax), &p.bar_desc, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(points: &[(f64, f64)], log: bool) -> XyPanel {
        XyPanel {
            log_x: log,
            log_y: log,
            ..XyPanel::linear(
                "t",
                "x",
                "y",
                vec![Series {
                    label: "a".into(),
                    points: points.iter().map(|&(x, y)| (x, y, 0.0)).collect(),
                    line: false,
                    colour: 0,
                }],
            )
        }
    }

    #[test]
    fn the_legend_goes_to_the_emptiest_corner() {
        let corner = |pts: &[(f64, f64)], log| {
            let (xr, yr) = if log {
                (1.0..1e4, 1e-3..1.0)
            } else {
                (0.0..10.0, 0.0..1.0)
            };
            legend_corner(&panel(pts, log), &xr, &yr)
        };
        // Nothing anywhere: upper right.
        assert!(matches!(
            corner(&[], false),
            SeriesLabelPosition::UpperRight
        ));
        // A rising line fills the upper right and lower left.
        let rising: Vec<(f64, f64)> = (0..=10).map(|i| (i as f64, i as f64 / 10.0)).collect();
        assert!(matches!(
            corner(&rising, false),
            SeriesLabelPosition::UpperLeft
        ));
        // Points in every corner but the lower right.
        let three = [(9.0, 0.9), (1.0, 0.9), (1.0, 0.1)];
        assert!(matches!(
            corner(&three, false),
            SeriesLabelPosition::LowerRight
        ));
        // On log axes: (2e3, 0.5) is in the upper right (0.83, 0.90), as a
        // linear reading (0.2, 0.5) would not say.
        let log = [(2e3, 0.5), (1.5, 0.5), (1.5, 1.5e-3)];
        assert!(matches!(
            corner(&log, true),
            SeriesLabelPosition::LowerRight
        ));
    }
}
