//! The report's figures, drawn with `plotters` to SVG and PNG. Text uses the
//! DejaVu Sans font shipped by the `dejavu` crate (through plotters' `ab_glyph`
//! support), so nothing depends on the fonts installed on the machine.
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The font family name the figures use.
pub(crate) const FONT: &str = "sans-serif";

/// Why a figure or a map could not be drawn or written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The embedded font (`DejaVu Sans` or `DejaVu Sans Bold`) is unusable.
    #[error("the embedded {0} font could not be loaded")]
    Font(&'static str),
    /// plotters could not draw an element.
    #[error("{0}")]
    Draw(String),
    /// A file could not be written.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> PlotError {
        PlotError::Draw(e.to_string())
    }
}

/// A [`PlotError::File`] of `path`.
pub(crate) fn file_error(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::File {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Registers the embedded font once.
pub(crate) fn register_font() -> Result<(), PlotError> {
    static DONE: OnceLock<Result<(), PlotError>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| PlotError::Font("DejaVu Sans"))?;
        plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold())
            .map_err(|_| PlotError::Font("DejaVu Sans Bold"))
    })
    .clone()
}

/// How a series' points are marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Hollow triangle.
    Triangle,
    /// Filled square.
    Square,
    /// Cross.
    Cross,
}

/// One line of a [`LineChart`].
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Dashed line.
    pub dashed: bool,
    /// Marker of the points.
    pub marker: Marker,
    /// Mark every k-th point only (and the last); 0 or 1: every point.
    pub marker_every: usize,
    /// Points `(x, y)` joined by the line.
    pub points: Vec<(f64, f64)>,
    /// Vertical whiskers `(x, low, high)` (e.g. min and max over seeds).
    pub whiskers: Vec<(f64, f64, f64)>,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// Upper left corner.
    UpperLeft,
    /// Upper right corner.
    UpperRight,
    /// Lower right corner.
    LowerRight,
    /// Lower left corner.
    LowerLeft,
}

/// A line chart with optional logarithmic axes.
#[derive(Debug, Clone)]
pub struct LineChart {
    /// Title drawn above the plot.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: String,
    /// Y axis label, with unit.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The lines.
    pub series: Vec<Series>,
    /// Legend position.
    pub legend: Legend,
}

/// One front of a [`FrontsChart`].
#[derive(Debug, Clone)]
pub struct FrontSeries {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Objective vectors `[time s, cost, robots]`.
    pub points: Vec<[f64; 3]>,
}

/// Fronts in three pairwise projections (time-cost, time-robots, cost-robots).
#[derive(Debug, Clone)]
pub struct FrontsChart {
    /// Title.
    pub title: String,
    /// The fronts (e.g. one per iteration).
    pub fronts: Vec<FrontSeries>,
}

/// A figure to draw.
#[derive(Debug, Clone)]
pub enum Figure {
    /// A line chart.
    Lines(LineChart),
    /// Front projections.
    Fronts(FrontsChart),
}

impl Figure {
    /// Pixel size of the figure.
    fn size(&self) -> (u32, u32) {
        match self {
            Figure::Lines(_) => (1100, 700),
            Figure::Fronts(_) => (1650, 560),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE)?;
        match self {
            Figure::Lines(c) => draw_lines(root, c),
            Figure::Fronts(c) => draw_fronts(root, c),
        }
    }
}

/// Writes `figure` as `stem.svg` and `stem.png`.
pub fn save(figure: &Figure, stem: &Path) -> Result<(), PlotError> {
    register_font()?;
    let size = figure.size();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(|e| file_error(&svg, e))?;
    }
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(|e| file_error(&png, e))?;
    }
    write_png(&png, size, &buf)
}

/// Encodes an RGB buffer as PNG with the best compression (plotters' own encoder
/// would pull in the `image` crate and compress less).
fn write_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> Result<(), PlotError> {
    let fail = |e: &dyn std::fmt::Display| file_error(path, e);
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = enc.write_header().map_err(|e| fail(&e))?;
    writer.write_image_data(rgb).map_err(|e| fail(&e))?;
    writer.finish().map_err(|e| fail(&e))
}

/// A tick label: up to 4 significant digits, no trailing zeros (`0.009`, `1000`,
/// `2.5`).
pub fn tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i64;
    let decimals = (3 - mag).clamp(0, 12) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Axis range covering `values` with a margin (multiplicative on a log axis).
fn range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let v: Vec<f64> = values
        .filter(|x| x.is_finite() && (!log || *x > 0.0))
        .collect();
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = if hi / lo < 1.5 {
            (lo / 1.5, hi * 1.5)
        } else {
            (lo, hi)
        };
        (lo / 1.3, hi * 1.3)
    } else {
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        let lo2 = if lo >= 0.0 && lo - 0.05 * span < 0.0 {
            0.0
        } else {
            lo - 0.05 * span
        };
        (lo2, hi + 0.08 * span)
    }
}

fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &LineChart,
) -> Result<(), PlotError> {
    let xs = c.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = c.series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.1)
            .chain(s.whiskers.iter().flat_map(|w| [w.1, w.2]))
    });
    let (x0, x1) = range(xs, c.log_x);
    let (y0, y1) = range(ys, c.log_y);
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(&c.title, (FONT, 26).into_font().style(FontStyle::Bold))
        .margin(18)
        .x_label_area_size(60)
        .y_label_area_size(90);
    match (c.log_x, c.log_y) {
        (true, true) => lines_into(
            builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?,
            c,
        ),
        (true, false) => lines_into(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?, c),
        (false, true) => lines_into(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?, c),
        (false, false) => lines_into(builder.build_cartesian_2d(x0..x1, y0..y1)?, c),
    }
}

fn style_of(color: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: color.to_rgba(),
        filled: true,
        stroke_width: width,
    }
}

fn lines_into<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    c: &LineChart,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .axis_desc_style((FONT, 20))
        .label_style((FONT, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()?;
    for s in &c.series {
        draw_series(&mut chart, s, c.log_x, c.log_y)?;
    }
    let pos = match c.legend {
        Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
        Legend::UpperRight => SeriesLabelPosition::UpperRight,
        Legend::LowerRight => SeriesLabelPosition::LowerRight,
        Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
    };
    chart
        .configure_series_labels()
        .position(pos)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// One series: its line (with the legend entry), whiskers and markers; points
/// a log axis cannot show are left out.
fn draw_series<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    s: &Series,
    log_x: bool,
    log_y: bool,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let keep = |x: f64, y: f64| {
        x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0)
    };
    let pts: Vec<(f64, f64)> = s
        .points
        .iter()
        .copied()
        .filter(|&(x, y)| keep(x, y))
        .collect();
    let line = style_of(s.color, 2);
    let anno = if s.dashed {
        chart.draw_series(DashedLineSeries::new(pts.clone(), 10, 6, line))?
    } else {
        chart.draw_series(LineSeries::new(pts.clone(), line))?
    };
    let (color, dashed, marker) = (s.color, s.dashed, s.marker);
    anno.label(s.label.clone()).legend(move |(x, y)| {
        let style = style_of(color, 2);
        let (a, b) = if dashed {
            ((0, 8), (15, 26))
        } else {
            ((0, 26), (26, 26))
        };
        EmptyElement::at((x, y))
            + PathElement::new(vec![(a.0, 0), (a.1, 0)], style)
            + PathElement::new(vec![(b.0, 0), (b.1, 0)], style)
            + marker_element((13, 0), marker, color)
    });
    for &(x, lo, hi) in &s.whiskers {
        if keep(x, lo) && keep(x, hi) {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, lo), (x, hi)],
                style_of(s.color, 1),
            )))?;
        }
    }
    let every = s.marker_every.max(1);
    chart.draw_series(
        pts.iter()
            .enumerate()
            .filter(|(i, _)| i % every == 0 || *i + 1 == pts.len())
            .map(|(_, &p)| EmptyElement::at(p) + marker_element((0, 0), s.marker, s.color)),
    )?;
    Ok(())
}

fn marker_element<DB: DrawingBackend>(
    at: (i32, i32),
    m: Marker,
    color: RGBColor,
) -> DynElement<'static, DB, (i32, i32)> {
    match m {
        Marker::Circle => Circle::new(at, 5, color.filled()).into_dyn(),
        Marker::Square => {
            Rectangle::new([(at.0 - 4, at.1 - 4), (at.0 + 4, at.1 + 4)], color.filled()).into_dyn()
        }
        Marker::Triangle => Polygon::new(
            vec![(at.0, at.1 - 6), (at.0 - 6, at.1 + 5), (at.0 + 6, at.1 + 5)],
            color.filled(),
        )
        .into_dyn(),
        Marker::Cross => Cross::new(at, 5, style_of(color, 2)).into_dyn(),
    }
}

fn draw_fronts<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &FrontsChart,
) -> Result<(), PlotError> {
    let area = root.titled(&c.title, (FONT, 24).into_font().style(FontStyle::Bold))?;
    let (_, h) = area.dim_in_pixel();
    let (plots, strip) = area.split_vertically(h.saturating_sub(44));
    let panels = plots.split_evenly((1, 3));
    let axes: [(usize, usize, &str, &str); 3] = [
        (0, 1, "arrival time (s)", "cost (cost units)"),
        (0, 2, "arrival time (s)", "robots (count)"),
        (1, 2, "cost (cost units)", "robots (count)"),
    ];
    let n = c.fronts.len();
    // Earlier fronts are drawn larger and underneath, so that a point kept over
    // several iterations shows as concentric rings.
    let radius = |k: usize| 3 + 2 * (n.saturating_sub(1 + k)) as i32;
    for (panel, &(ix, iy, xl, yl)) in panels.iter().zip(axes.iter()) {
        let all = || c.fronts.iter().flat_map(|f| f.points.iter());
        let (x0, x1) = range(all().map(|p| p[ix]), false);
        let (y0, y1) = range(all().map(|p| p[iy]), false);
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(xl)
            .y_desc(yl)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FONT, 18))
            .label_style((FONT, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(200, 200, 200))
            .draw()?;
        for (k, f) in c.fronts.iter().enumerate() {
            let color = f.color;
            let r = radius(k);
            chart.draw_series(f.points.iter().map(|p| {
                EmptyElement::at((p[ix], p[iy]))
                    + Circle::new((0, 0), r, color.filled())
                    + Circle::new((0, 0), r, BLACK.mix(0.35))
            }))?;
        }
    }
    legend_strip(&strip, c)
}

/// The fronts' legend: a strip below the panels.
fn legend_strip<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    c: &FrontsChart,
) -> Result<(), PlotError> {
    let (w, _) = strip.dim_in_pixel();
    let slot = (w as i32 - 40) / c.fronts.len().max(1) as i32;
    for (k, f) in c.fronts.iter().enumerate() {
        let x = 40 + slot * k as i32;
        strip.draw(&Circle::new((x, 20), 7, f.color.filled()))?;
        strip.draw(&Circle::new((x, 20), 7, BLACK.mix(0.35)))?;
        strip.draw(&Text::new(
            f.label.clone(),
            (x + 14, 11),
            (FONT, 17).into_font(),
        ))?;
    }
    Ok(())
}

/// A sequential palette from light to dark (for iterations).
pub fn sequential(k: usize, n: usize) -> RGBColor {
    // Viridis-like stops.
    const STOPS: [(u8, u8, u8); 5] = [
        (253, 231, 37),
        (94, 201, 98),
        (33, 145, 140),
        (59, 82, 139),
        (68, 1, 84),
    ];
    let t = if n <= 1 {
        1.0
    } else {
        k as f64 / (n - 1) as f64
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}
