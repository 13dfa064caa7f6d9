//! Figures (line charts of curves, interval charts of estimates), drawn
//! with plotters as SVG and rasterised by resvg into a PNG beside it (for
//! viewers and documents that do not show SVG). The PNG's text uses the
//! system's fonts (DejaVu Sans where installed, as `cargo xtask` does);
//! both files are written atomically. A line chart's legend goes to the
//! corner where it hides the least of the lines, bands and labels.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::io::write_atomic;

/// A named line.
pub struct Series {
    /// Legend label.
    pub name: String,
    /// Points in x order.
    pub points: Vec<(f64, f64)>,
    /// Half-width of a shaded band around each point (e.g. the standard
    /// error across seeds), if any.
    pub band: Option<Vec<f64>>,
    /// Its colour, as an index into the palette; `None`: its position
    /// among the chart's series. (A report gives a method one index, so
    /// that it has one colour in every figure.)
    pub color: Option<usize>,
}

impl Series {
    /// A line without a band.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), points, band: None, color: None }
    }

    /// The mean of each x's values as a line, ± their standard error as a
    /// band (`values` in x order).
    pub fn mean_se(name: impl Into<String>, values: &[(f64, Vec<f64>)]) -> Self {
        let mut points = Vec::with_capacity(values.len());
        let mut band = Vec::with_capacity(values.len());
        for (x, v) in values {
            let (m, se) = crate::eval::mean_se(v);
            points.push((*x, m));
            band.push(if se.is_finite() { se } else { 0.0 });
        }
        Self { name: name.into(), points, band: Some(band), color: None }
    }

    /// The same series in palette colour `index`.
    pub fn with_color(self, index: usize) -> Self {
        Self { color: Some(index), ..self }
    }
}

/// A labelled point drawn over the lines.
pub struct Marker {
    /// Label written beside it.
    pub label: String,
    /// Position.
    pub at: (f64, f64),
}

/// A labelled dashed line across a chart at a reference value (such as
/// the expert's return): horizontal in [`line_chart`], under the series,
/// its label above its left end; vertical in [`interval_chart`].
pub struct Level {
    /// Label written beside it.
    pub label: String,
    /// Its value on the chart's value axis (y of a line chart, x of an
    /// interval chart).
    pub at: f64,
}

/// Draws `series` as lines, `markers` as labelled dots and `levels` as
/// dashed horizontal lines into the SVG file `path`, and the same figure
/// into the PNG beside it (`path` with the extension `png`), at twice the
/// SVG's size.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    markers: &[Marker],
    levels: &[Level],
) -> Result<(), PlotError> {
    let mut svg = String::new();
    draw(&mut svg, title, x_label, y_label, series, markers, levels)
        .map_err(|e| PlotError::Draw { path: path.to_owned(), message: e.to_string() })?;
    write_atomic(path, svg.as_bytes()).map_err(|source| PlotError::Write { path: path.to_owned(), source })?;
    let png_path = path.with_extension("png");
    let png = rasterise(&svg, 2.0).map_err(|source| PlotError::Rasterise { path: png_path.clone(), source })?;
    write_atomic(&png_path, &png).map_err(|source| PlotError::Write { path: png_path, source })
}

/// One row of an [`interval_chart`]: a value with its interval, in colour,
/// and a reference's value and interval under it, in grey.
pub struct Interval {
    /// Label written above the row.
    pub label: String,
    /// The value (a dot).
    pub value: f64,
    /// Its interval (a bar), if any.
    pub ci: Option<(f64, f64)>,
    /// The reference's value and interval (an open dot and a bar), if any.
    pub reference: Option<(f64, Option<(f64, f64)>)>,
    /// Its colour, a palette index as [`Series::color`]'s; `None`: its
    /// position among the rows.
    pub color: Option<usize>,
}

/// Draws `rows` top to bottom as dots with interval bars (a forest plot),
/// each with its reference under it and `levels` as dashed vertical lines,
/// into the SVG file `path` and the PNG beside it; `reference_name` says in
/// the axis label what the grey rows are. The x range is the rows' own, so
/// that the differences between them stay readable: a level outside it is
/// not drawn but named at that edge with an arrow.
pub fn interval_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    reference_name: &str,
    rows: &[Interval],
    levels: &[Level],
) -> Result<(), PlotError> {
    let mut svg = String::new();
    draw_intervals(&mut svg, title, x_label, reference_name, rows, levels)
        .map_err(|e| PlotError::Draw { path: path.to_owned(), message: e.to_string() })?;
    write_atomic(path, svg.as_bytes()).map_err(|source| PlotError::Write { path: path.to_owned(), source })?;
    let png_path = path.with_extension("png");
    let png = rasterise(&svg, 2.0).map_err(|source| PlotError::Rasterise { path: png_path.clone(), source })?;
    write_atomic(&png_path, &png).map_err(|source| PlotError::Write { path: png_path, source })
}

/// Errors of [`line_chart`]; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters could not draw the chart.
    #[error("{}: {message}", path.display())]
    Draw {
        /// The SVG file.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The SVG could not be rasterised.
    #[error("{}: {source}", path.display())]
    Rasterise {
        /// The PNG file.
        path: PathBuf,
        /// Why.
        source: RasterError,
    },
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Errors of [`rasterise`].
#[derive(Debug, thiserror::Error)]
pub enum RasterError {
    /// The SVG does not parse.
    #[error(transparent)]
    Svg(#[from] resvg::usvg::Error),
    /// The figure has no pixels.
    #[error("empty figure")]
    Empty,
    /// The figure has more pixels than tiny-skia draws.
    #[error("figure too large")]
    TooLarge,
    /// PNG encoding failed.
    #[error(transparent)]
    Png(#[from] png::EncodingError),
}

/// The system's fonts, loaded once; sans-serif is DejaVu Sans if present.
fn fonts() -> Arc<resvg::usvg::fontdb::Database> {
    static FONTS: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_system_fonts();
            if db.faces().any(|f| f.families.iter().any(|(name, _)| name == "DejaVu Sans")) {
                db.set_sans_serif_family("DejaVu Sans");
            }
            if db.is_empty() {
                eprintln!("warning: no system fonts found; PNG figures have no text (install fonts-dejavu-core)");
            }
            Arc::new(db)
        })
        .clone()
}

/// An SVG document as PNG bytes, scaled by `scale`.
pub fn rasterise(svg: &str, scale: f32) -> Result<Vec<u8>, RasterError> {
    use resvg::{tiny_skia, usvg};
    let options = usvg::Options { fontdb: fonts(), ..usvg::Options::default() };
    let tree = usvg::Tree::from_str(svg, &options)?;
    let size = tree.size().to_int_size().scale_by(scale).ok_or(RasterError::Empty)?;
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or(RasterError::TooLarge)?;
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    // The figures are opaque: RGB at the best compression is about a
    // third of tiny-skia's RGBA default.
    let rgb: Vec<u8> = pixmap
        .pixels()
        .iter()
        .flat_map(|p| {
            let c = p.demultiply();
            [c.red(), c.green(), c.blue()]
        })
        .collect();
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, pixmap.width(), pixmap.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// A tick label, in one unit per axis (from the axis' largest magnitude
/// `max_abs`): 0.25M when it reaches a million, 250k from ten thousand, else
/// integers for spans above 20 and two decimals below.
fn tick(v: f64, span: f64, max_abs: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if max_abs >= 1e6 {
        format!("{}M", trim(v / 1e6))
    } else if max_abs >= 1e4 {
        format!("{}k", trim(v / 1e3))
    } else if span > 20.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

/// Up to two decimals, without trailing zeros.
fn trim(v: f64) -> String {
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw(
    svg: &mut String,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    markers: &[Marker],
    levels: &[Level],
) -> DrawResult {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    let mut extend = |x: f64, y: f64| {
        if x.is_finite() && y.is_finite() {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    };
    for s in series {
        for (i, &(x, y)) in s.points.iter().enumerate() {
            let b = s.band.as_ref().and_then(|b| b.get(i)).copied().unwrap_or(0.0);
            extend(x, y - b);
            extend(x, y + b);
        }
    }
    for m in markers {
        extend(m.at.0, m.at.1);
    }
    // A level spans the x range of the rest; it widens only the y range.
    if x0 <= x1 {
        for y in levels.iter().map(|l| l.at).filter(|y| y.is_finite()) {
            (y0, y1) = (y0.min(y), y1.max(y));
        }
    }
    if !(x0 < x1) {
        (x0, x1) = (x0.min(0.0), x0.max(0.0) + 1.0);
    }
    if !(y0 < y1) {
        (y0, y1) = (y0.min(0.0) - 1.0, y1.max(0.0) + 1.0);
    }
    let pad = (y1 - y0) * 0.05;
    // Room on the right for the labels of markers at the last x.
    let x_end = x1;
    let x1 = x1 + (x1 - x0) * 0.12;
    let root = SVGBackend::with_string(svg, (800, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
    let x_span = x1 - x0;
    let y_span = y1 - y0;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&|x| tick(*x, x_span, x0.abs().max(x1.abs())))
        .y_label_formatter(&|y| tick(*y, y_span, y0.abs().max(y1.abs())))
        .draw()?;
    // The levels end where the data do, left of the markers' label room;
    // their labels are drawn over the series, so that a band cannot hide
    // them.
    let grey = BLACK.mix(0.7);
    let level_font = TextStyle::from(("sans-serif", 13).into_font()).color(&grey).pos(Pos::new(HPos::Left, VPos::Bottom));
    let drawn_levels: Vec<&Level> = levels.iter().filter(|l| l.at.is_finite()).collect();
    for l in &drawn_levels {
        let style = BLACK.mix(0.55).stroke_width(1);
        chart.draw_series(DashedLineSeries::new([(x0, l.at), (x_end, l.at)], 6, 4, style))?;
    }
    for (i, s) in series.iter().enumerate() {
        let color = Palette99::pick(s.color.unwrap_or(i)).to_rgba();
        if let Some(band) = &s.band {
            let upper = s.points.iter().zip(band).map(|(&(x, y), b)| (x, y + b));
            let lower: Vec<(f64, f64)> = s.points.iter().zip(band).map(|(&(x, y), b)| (x, y - b)).collect();
            let outline: Vec<(f64, f64)> = upper.chain(lower.into_iter().rev()).collect();
            chart.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.2).filled())))?;
        }
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    for l in &drawn_levels {
        chart.draw_series(std::iter::once(Text::new(format!(" {}", l.label), (x0, l.at), level_font.clone())))?;
    }
    for m in markers {
        chart.draw_series(std::iter::once(Circle::new(m.at, 5, BLACK.filled())))?;
        chart.draw_series(std::iter::once(Text::new(format!(" {}", m.label), m.at, ("sans-serif", 14))))?;
    }
    // What the legend would cover, in the plotting area's pixels.
    let base = chart.plotting_area().get_base_pixel();
    let to_pixel = |p: (f64, f64)| {
        let (x, y) = chart.as_coord_spec().translate(&p);
        ((x - base.0) as f64, (y - base.1) as f64)
    };
    let mut ink = Ink::default();
    for s in series {
        let pixels: Vec<((f64, f64), f64)> = s
            .points
            .iter()
            .enumerate()
            .filter(|(_, (x, y))| x.is_finite() && y.is_finite())
            .map(|(i, &(x, y))| {
                let b = s.band.as_ref().and_then(|b| b.get(i)).copied().filter(|b| b.is_finite()).unwrap_or(0.0);
                let half = (to_pixel((x, y - b)).1 - to_pixel((x, y + b)).1).abs() / 2.0;
                (to_pixel((x, y)), half)
            })
            .collect();
        ink.polyline(&pixels);
    }
    for l in &drawn_levels {
        let (a, b) = (to_pixel((x0, l.at)), to_pixel((x_end, l.at)));
        ink.polyline(&[(a, 0.0), (b, 0.0)]);
        let width = 7.0 * (l.label.chars().count() + 1) as f64;
        ink.boxes.push([a.0, a.1 - 16.0, a.0 + width, a.1]);
    }
    for m in markers {
        let (px, py) = to_pixel(m.at);
        ink.boxes.push([px - 5.0, py - 8.0, px + 8.0 * (m.label.chars().count() + 1) as f64, py + 8.0]);
    }
    // Every series has a legend entry (its key is drawn even without a name).
    let names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();
    let legend = legend_size(&names)?;
    let area = chart.plotting_area().dim_in_pixel();
    let corner = ink.emptiest_corner(legend, (f64::from(area.0), f64::from(area.1)));
    chart.configure_series_labels().position(corner).border_style(BLACK).background_style(WHITE.mix(0.8)).draw()?;
    root.present()?;
    Ok(())
}

/// The legend's size in pixels as plotters lays it out
/// (`SeriesLabelStyle::draw`: its default 12-point font, a margin of 10
/// around the lines and 30 for the key).
fn legend_size(names: &[&str]) -> Result<(f64, f64), plotters::style::FontError> {
    if names.is_empty() {
        return Ok((0.0, 0.0));
    }
    let font: TextStyle = ("sans-serif", 12).into_font().into();
    let mut text = MultiLineText::<_, &str>::new((0, 0), &font);
    for n in names {
        text.push_line(*n);
    }
    let (w, h) = text.estimate_dimension()?;
    Ok((f64::from(w) + 30.0 + 20.0, f64::from(h) + 20.0))
}

/// What a chart has drawn, for placing its legend where it hides the
/// least: points sampled along its lines (with their bands' half-heights)
/// and the boxes of its labels. Plotters offers fixed positions only (no
/// "best", as matplotlib's `loc="best"`), so we score its four corners.
#[derive(Default)]
struct Ink {
    /// Pixel points along the lines, each with its band's half-height.
    points: Vec<((f64, f64), f64)>,
    /// Label boxes `[left, top, right, bottom]`.
    boxes: Vec<[f64; 4]>,
}

impl Ink {
    /// Samples a line every 2 pixels.
    fn polyline(&mut self, points: &[((f64, f64), f64)]) {
        if let [only] = points {
            self.points.push(*only);
        }
        for w in points.windows(2) {
            let (((x0, y0), b0), ((x1, y1), b1)) = (w[0], w[1]);
            let steps = ((x1 - x0).hypot(y1 - y0) / 2.0).ceil().clamp(1.0, 4000.0) as usize;
            for k in 0..steps {
                let t = k as f64 / steps as f64;
                self.points.push(((x0 + t * (x1 - x0), y0 + t * (y1 - y0)), b0 + t * (b1 - b0)));
            }
        }
        if let Some(last) = points.last().filter(|_| points.len() > 1) {
            self.points.push(*last);
        }
    }

    /// How much of the ink the box `[left, top, right, bottom]` covers: a
    /// line's sample counts 1, a band 1 per 20 pixels of its height inside
    /// the box, a label 50.
    fn covered(&self, r: [f64; 4]) -> f64 {
        let mut score = 0.0;
        for &((x, y), b) in &self.points {
            if x < r[0] || x > r[2] {
                continue;
            }
            if (r[1]..=r[3]).contains(&y) {
                score += 1.0;
            }
            let overlap = (y + b).min(r[3]) - (y - b).max(r[1]);
            if overlap > 0.0 {
                score += overlap / 20.0;
            }
        }
        for q in &self.boxes {
            if q[0] < r[2] && r[0] < q[2] && q[1] < r[3] && r[1] < q[3] {
                score += 50.0;
            }
        }
        score
    }

    /// The corner of an `area`-sized plotting area where a legend of size
    /// `legend` covers the least (at plotters' 5-pixel inset); ties go to
    /// the earlier of lower right (rising curves leave it free), upper
    /// right, lower left, upper left.
    fn emptiest_corner(&self, legend: (f64, f64), area: (f64, f64)) -> SeriesLabelPosition {
        let (w, h) = legend;
        let (left, right) = (5.0, area.0 - w - 5.0);
        let (top, bottom) = (5.0, area.1 - h - 5.0);
        let corners = [
            (SeriesLabelPosition::LowerRight, right, bottom),
            (SeriesLabelPosition::UpperRight, right, top),
            (SeriesLabelPosition::LowerLeft, left, bottom),
            (SeriesLabelPosition::UpperLeft, left, top),
        ];
        let mut best = (SeriesLabelPosition::LowerRight, f64::INFINITY);
        for (corner, x, y) in corners {
            let score = self.covered([x, y, x + w, y + h]);
            if score < best.1 {
                best = (corner, score);
            }
        }
        best.0
    }
}

fn draw_intervals(svg: &mut String, title: &str, x_label: &str, reference_name: &str, rows: &[Interval], levels: &[Level]) -> DrawResult {
    let finite = |v: &f64| v.is_finite();
    let mut xs: Vec<f64> = Vec::new();
    for r in rows {
        let (rv, rci) = r.reference.unwrap_or((f64::NAN, None));
        let cis = [r.ci, rci].into_iter().flatten().flat_map(|(a, b)| [a, b]);
        xs.extend([r.value, rv].into_iter().chain(cis).filter(finite));
    }
    let (mut x0, mut x1) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    if !(x0 < x1) {
        (x0, x1) = if x0.is_finite() { (x0 - 1.0, x0 + 1.0) } else { (0.0, 1.0) };
    }
    let pad = (x1 - x0) * 0.05;
    let n = rows.len();
    // One unit of y per row, the first row on top: its label above the
    // line, its own dot and bar at +0.1, the reference's at −0.15; above
    // the first row's label, a strip for the levels' labels, one line
    // each (two levels close together would otherwise overlap).
    let shown = levels.iter().filter(|l| l.at.is_finite()).count().max(1);
    let height = 125 + 48 * n as u32 + 14 * (shown as u32 - 1);
    let line = 14.0 / 48.0;
    let top = n as f64 - 0.05 + line * (shown - 1) as f64;
    let root = SVGBackend::with_string(svg, (800, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(12)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), -0.5..top)?;
    let x_span = x1 - x0;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .disable_y_mesh()
        .y_labels(0)
        .x_desc(format!("{x_label}; open, grey: {reference_name}"))
        .x_label_formatter(&|x| tick(*x, x_span, x0.abs().max(x1.abs())))
        .draw()?;
    let grey = BLACK.mix(0.7);
    let (left, right) = (x0 - pad, x1 + pad);
    for (i, l) in levels.iter().filter(|l| l.at.is_finite()).enumerate() {
        // The label on the inner side of its line, so that it stays inside;
        // a level beyond an edge gets its label there, with an arrow.
        let (at, h, text) = if l.at < left {
            (left, HPos::Left, format!(" ← {}", l.label))
        } else if l.at > right {
            (right, HPos::Right, format!("{} → ", l.label))
        } else {
            chart.draw_series(DashedLineSeries::new([(l.at, -0.5), (l.at, top)], 6, 4, BLACK.mix(0.55).stroke_width(1)))?;
            if l.at > (x0 + x1) / 2.0 { (l.at, HPos::Right, format!("{} ", l.label)) } else { (l.at, HPos::Left, format!(" {}", l.label)) }
        };
        let font = TextStyle::from(("sans-serif", 13).into_font()).color(&grey).pos(Pos::new(h, VPos::Top));
        chart.draw_series(std::iter::once(Text::new(text, (at, top - line * i as f64), font)))?;
    }
    let whisker = |(a, b): (f64, f64), y: f64, style: ShapeStyle| {
        [
            PathElement::new(vec![(a, y), (b, y)], style),
            PathElement::new(vec![(a, y - 0.06), (a, y + 0.06)], style),
            PathElement::new(vec![(b, y - 0.06), (b, y + 0.06)], style),
        ]
    };
    for (i, r) in rows.iter().enumerate() {
        let y = (n - 1 - i) as f64;
        let color = Palette99::pick(r.color.unwrap_or(i)).to_rgba();
        let font = TextStyle::from(("sans-serif", 14).into_font()).pos(Pos::new(HPos::Left, VPos::Bottom));
        chart.draw_series(std::iter::once(Text::new(r.label.clone(), (left, y + 0.3), font)))?;
        if let Some((v, ci)) = r.reference {
            if let Some(ci) = ci.filter(|(a, b)| a.is_finite() && b.is_finite()) {
                chart.draw_series(whisker(ci, y - 0.15, grey.stroke_width(2)))?;
            }
            if v.is_finite() {
                chart.draw_series(std::iter::once(Circle::new((v, y - 0.15), 5, WHITE.filled())))?;
                chart.draw_series(std::iter::once(Circle::new((v, y - 0.15), 5, grey.stroke_width(2))))?;
            }
        }
        if let Some(ci) = r.ci.filter(|(a, b)| a.is_finite() && b.is_finite()) {
            chart.draw_series(whisker(ci, y + 0.1, color.stroke_width(3)))?;
        }
        if r.value.is_finite() {
            chart.draw_series(std::iter::once(Circle::new((r.value, y + 0.1), 6, color.filled())))?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels() {
        // One unit along an axis.
        assert_eq!(tick(200_000.0, 1.1e6, 1.1e6), "0.2M");
        assert_eq!(tick(1_000_000.0, 1.1e6, 1.1e6), "1M");
        assert_eq!(tick(8_000.0, 2e4, 2e4), "8k");
        assert_eq!(tick(250_000.0, 3e5, 3e5), "250k");
        assert_eq!(tick(-656.2, 2000.0, 2000.0), "-656");
        assert_eq!(tick(0.25, 1.0, 1.0), "0.25");
        assert_eq!(tick(0.0, 1e6, 1e6), "0");
    }

    #[test]
    fn writes_an_svg_with_the_labels() {
        let path = std::env::temp_dir().join(format!("mgail-plot-{}.svg", std::process::id()));
        let series = [
            Series::line("seed 0", vec![(0.0, 1.0), (1.0, 3.0)]),
            Series::mean_se("mean", &[(0.0, vec![1.0, 2.0]), (1.0, vec![2.0, 4.0])]),
        ];
        line_chart(&path, "Title", "x", "y", &series, &[Marker { label: "50 %".into(), at: (0.5, 2.0) }], &[]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("Title") && svg.contains("seed 0") && svg.contains("50 %"));
        assert!(svg.contains("<polygon"), "the ± SE band is drawn");
        // The PNG beside it: twice the size, mostly white, with drawn pixels.
        let png_path = path.with_extension("png");
        let png = std::fs::read(&png_path).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let (w, h) = (u32::from_be_bytes(png[16..20].try_into().unwrap()), u32::from_be_bytes(png[20..24].try_into().unwrap()));
        assert_eq!((w, h), (1600, 960));
        let pixmap = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
        let dark = |x0: u32, x1: u32, y0: u32, y1: u32| {
            (y0..y1).flat_map(|y| (x0..x1).map(move |x| (x, y))).filter(|&(x, y)| pixmap.pixel(x, y).unwrap().red() < 128).count()
        };
        // The title's glyphs (top centre: text needs a font) and the lines.
        assert!(dark(700, 900, 0, 60) > 50, "no title drawn: {}", dark(700, 900, 0, 60));
        assert!(dark(0, 1600, 0, 960) > 2000);
        std::fs::remove_file(png_path).unwrap();
        let m = Series::mean_se("m", &[(0.0, vec![1.0, 3.0])]);
        assert_eq!(m.points, vec![(0.0, 2.0)]);
        assert_eq!(m.band, Some(vec![1.0]));
        std::fs::remove_file(path).unwrap();
    }

    /// An interval chart: a row per estimate, top to bottom, with its
    /// label, a filled dot and bar, and the reference's open dot and bar;
    /// a missing interval has no bar; a level inside the rows' range is a
    /// dashed line, one outside is named at its edge.
    #[test]
    fn interval_chart_draws_every_row() {
        let path = std::env::temp_dir().join(format!("mgail-plot-intervals-{}.svg", std::process::id()));
        let row = |label: &str, value: f64, ci: Option<(f64, f64)>, reference: Option<(f64, Option<(f64, f64)>)>| Interval {
            label: label.into(),
            value,
            ci,
            reference,
            color: None,
        };
        // The first row's interval sets the x range, [0.2, 0.95] padded.
        let rows = [row("first", 0.8, Some((0.2, 0.95)), Some((0.6, Some((0.5, 0.7))))), row("second", 0.3, None, Some((0.6, None)))];
        let levels = [Level { label: "inside".into(), at: 0.55 }, Level { label: "expert".into(), at: 1.0 }];
        interval_chart(&path, "Aggregates", "score", "the reference", &rows, &levels).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        for text in ["Aggregates", "first", "second", " inside", "expert → ", "score; open, grey: the reference"] {
            assert!(svg.contains(text), "no `{text}`");
        }
        // Dots: two values, two references (each a white fill and a ring).
        assert_eq!(svg.matches("<circle").count(), 6, "{svg}");
        // The first row is above the second: its label has the smaller y.
        let y_of = |label: &str| {
            let lines: Vec<&str> = svg.lines().collect();
            let i = lines.iter().position(|l| l.trim() == label).unwrap();
            let tag = lines[i - 1];
            let at = tag.find(" y=\"").unwrap() + 4;
            tag[at..].split('"').next().unwrap().parse::<f64>().unwrap()
        };
        assert!(y_of("first") < y_of("second"));
        // The height grows with the rows: 125 + 48 per row, doubled in the
        // PNG, and 14 more per level label after the first (one line each).
        let height = |p: &Path| u32::from_be_bytes(std::fs::read(p.with_extension("png")).unwrap()[20..24].try_into().unwrap());
        assert_eq!(height(&path), 2 * (125 + 48 * 2 + 14));
        // Each interval is three strokes (the bar and its two ends): giving
        // the second row and its reference intervals adds six; moving the
        // outside level in adds its dashes.
        let strokes = |s: &str| s.matches("<polyline").count();
        let both = [
            row("first", 0.8, Some((0.2, 0.95)), Some((0.6, Some((0.5, 0.7))))),
            row("second", 0.3, Some((0.25, 0.35)), Some((0.6, Some((0.5, 0.7))))),
        ];
        interval_chart(&path, "Aggregates", "score", "the reference", &both, &levels).unwrap();
        let with_bars = std::fs::read_to_string(&path).unwrap();
        assert_eq!(strokes(&with_bars), strokes(&svg) + 6);
        let inside = [Level { label: "inside".into(), at: 0.55 }, Level { label: "expert".into(), at: 0.85 }];
        interval_chart(&path, "Aggregates", "score", "the reference", &rows, &inside).unwrap();
        let drawn = std::fs::read_to_string(&path).unwrap();
        assert!(strokes(&drawn) > strokes(&svg) + 3 && !drawn.contains("→"));
        std::fs::remove_file(path.with_extension("png")).unwrap();
        std::fs::remove_file(path).unwrap();
    }

    /// The legend goes to the corner whose box covers the least of what
    /// is drawn: lines count by their samples, bands by their height,
    /// labels whole; ties keep lower right.
    #[test]
    fn the_legend_takes_the_emptiest_corner() {
        let area = (700.0, 400.0);
        let legend = (100.0, 60.0);
        let line = |points: &[(f64, f64)], band: f64| {
            let mut ink = Ink::default();
            ink.polyline(&points.iter().map(|&p| (p, band)).collect::<Vec<_>>());
            ink
        };
        assert_eq!(Ink::default().emptiest_corner(legend, area), SeriesLabelPosition::LowerRight);
        // A rising line leaves the lower right free.
        assert_eq!(line(&[(0.0, 400.0), (700.0, 0.0)], 0.0).emptiest_corner(legend, area), SeriesLabelPosition::LowerRight);
        // A line along the bottom: the upper right, the first free corner.
        assert_eq!(line(&[(0.0, 380.0), (700.0, 380.0)], 0.0).emptiest_corner(legend, area), SeriesLabelPosition::UpperRight);
        // Along the bottom and the right half's top: the upper left.
        let mut ink = line(&[(0.0, 380.0), (700.0, 380.0)], 0.0);
        ink.polyline(&[((350.0, 20.0), 0.0), ((700.0, 20.0), 0.0)]);
        assert_eq!(ink.emptiest_corner(legend, area), SeriesLabelPosition::UpperLeft);
        // A band covers too: a line through the middle of the right half
        // whose band fills it, beside a bare line through the left half's
        // middle (outside either left corner's box).
        let mut ink = line(&[(0.0, 200.0), (340.0, 200.0)], 0.0);
        ink.polyline(&[((360.0, 200.0), 200.0), ((700.0, 200.0), 200.0)]);
        assert_eq!(ink.emptiest_corner(legend, area), SeriesLabelPosition::LowerLeft);
        // A label in the lower left moves it on to the upper left.
        ink.boxes.push([10.0, 350.0, 60.0, 366.0]);
        assert_eq!(ink.emptiest_corner(legend, area), SeriesLabelPosition::UpperLeft);
        // In a drawn chart: a flat series along the bottom puts the legend's
        // frame in the plotting area's upper part (SVG y grows down).
        let path = std::env::temp_dir().join(format!("mgail-plot-legend-{}.svg", std::process::id()));
        let frame_y = |series: &[Series]| {
            line_chart(&path, "T", "x", "y", series, &[], &[]).unwrap();
            let svg = std::fs::read_to_string(&path).unwrap();
            let frame = svg.lines().find(|l| l.starts_with("<rect") && l.contains("fill=\"none\" stroke=\"#000000\"")).unwrap().to_owned();
            let at = frame.find(" y=\"").unwrap() + 4;
            frame[at..].split('"').next().unwrap().parse::<f64>().unwrap()
        };
        // (Names long enough that the legend reaches over the data, not
        // only over the room right of them.)
        let name = |n: &str| format!("{n}, a series with a name long enough to matter");
        let flat =
            [Series::line(name("low"), (0..=10).map(|i| (f64::from(i), 0.0)).collect()), Series::line(name("high"), vec![(0.0, 10.0)])];
        let rising = [Series::line(name("up"), (0..=10).map(|i| (f64::from(i), f64::from(i))).collect())];
        assert!(frame_y(&flat) < 120.0, "the frame is at y = {}", frame_y(&flat));
        assert!(frame_y(&rising) > 240.0, "the frame is at y = {}", frame_y(&rising));
        std::fs::remove_file(path.with_extension("png")).unwrap();
        std::fs::remove_file(path).unwrap();
    }

    /// A level is a dashed line with its label, and the y axis grows to
    /// hold it; a level that is not a number is left out.
    #[test]
    fn levels_are_dashed_lines_inside_the_y_range() {
        let path = std::env::temp_dir().join(format!("mgail-plot-levels-{}.svg", std::process::id()));
        let series = [Series::line("run", vec![(0.0, 1.0), (10.0, 3.0)])];
        let levels = [Level { label: "expert 40".into(), at: 40.0 }, Level { label: "ignored".into(), at: f64::NAN }];
        line_chart(&path, "T", "x", "y", &series, &[], &levels).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        let without = std::env::temp_dir().join(format!("mgail-plot-levels-none-{}.svg", std::process::id()));
        line_chart(&without, "T", "x", "y", &series, &[], &[]).unwrap();
        let plain = std::fs::read_to_string(&without).unwrap();
        assert!(svg.contains("expert 40") && !svg.contains("ignored"));
        // The y ticks (right-aligned labels, their text on the next line)
        // reach the level; they stop at 3 without it.
        let top_tick = |s: &str| {
            let lines: Vec<&str> = s.lines().collect();
            lines
                .windows(2)
                .filter(|w| w[0].contains("text-anchor=\"end\""))
                .filter_map(|w| w[1].trim().parse::<f64>().ok())
                .fold(f64::MIN, f64::max)
        };
        assert!(top_tick(&svg) >= 35.0, "top y tick {}", top_tick(&svg));
        assert!((3.0..10.0).contains(&top_tick(&plain)), "top y tick {}", top_tick(&plain));
        // Dashes: one line of 2 points becomes many short segments.
        let lines = |s: &str| s.matches("<line").count() + s.matches("<polyline").count();
        assert!(lines(&svg) > lines(&plain) + 5, "{} vs {}", lines(&svg), lines(&plain));
        for p in [&path, &without] {
            std::fs::remove_file(p).unwrap();
            std::fs::remove_file(p.with_extension("png")).unwrap();
        }
    }
}
