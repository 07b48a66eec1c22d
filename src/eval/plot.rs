//! What every figure of the evaluation reports shares (plotters, drawn into a buffer and encoded
//! by `image`): the canvas, the chart frame, the axes and the legend. The figures themselves are
//! drawn by the evaluations that own their data ([`super::fill`], [`super::viscosity`]).
//! Text uses the bundled DejaVu Sans (`assets/fonts`, Bitstream Vera licence), so plots look the
//! same on every machine, fonts installed or not.

use anyhow::{anyhow, Context, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

/// Every figure's size, pixels.
const SIZE: (u32, u32) = (800, 500);

/// A figure's canvas: the whole PNG.
pub(super) type Figure<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// A chart of numbers against numbers (metres, percent, frames, cSt) on a figure.
pub(super) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The label of a category axis with category k spanning [k, k + 1): its name at the centre tick,
/// nothing at the others.
pub(super) fn category_label(names: &[String], x: f64) -> String {
    let k = x.floor() as usize;
    if (x - x.floor() - 0.5).abs() < 0.01 && k < names.len() {
        names[k].clone()
    } else {
        String::new()
    }
}

/// Draws into an RGB buffer with `draw`, then writes it as PNG at `path` (atomically).
pub(super) fn png(path: &Path, draw: impl FnOnce(Figure) -> Result<()>) -> Result<()> {
    register_font();
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        draw(root.clone())?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, buf).context("plot buffer")?;
    let mut encoded = std::io::Cursor::new(Vec::new());
    img.write_to(&mut encoded, image::ImageFormat::Png)
        .with_context(|| format!("{}: cannot encode", path.display()))?;
    crate::io::write_atomically(path, encoded.get_ref())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// A plotting error as an [`anyhow::Error`].
pub(super) fn e<E: std::fmt::Display>(x: E) -> anyhow::Error {
    anyhow!("plotting: {x}")
}

/// The series legend every plot uses: a light box with a black border.
pub(super) fn legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)
}

/// The frame of a chart on `root`: its `caption` (`caption_px` high), a 15-pixel margin and the
/// label areas beside the x and the y axis (`label_areas`, pixels); the caller sets the ranges.
pub(super) fn chart_on<'a, 'b, 'c>(
    root: &'a Figure<'b>,
    caption: impl AsRef<str>,
    caption_px: u32,
    label_areas: (u32, u32),
) -> ChartBuilder<'a, 'c, BitMapBackend<'b>> {
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(caption, ("sans-serif", caption_px))
        .margin(15)
        .x_label_area_size(label_areas.0)
        .y_label_area_size(label_areas.1);
    builder
}

/// The axes of `chart` with a grid, `x_desc` under the x axis and `y_desc` beside the y axis,
/// tick labels 14 pixels high; the caller may change more before it draws them.
pub(super) fn axes<'a, 'b, 'm>(
    chart: &'m mut Chart<'a, 'b>,
    x_desc: &str,
    y_desc: &str,
) -> plotters::chart::MeshStyle<'a, 'm, RangedCoordf64, RangedCoordf64, BitMapBackend<'b>> {
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 14));
    mesh
}

/// Draws the axes of a chart whose x axis holds the categories `names`, category k spanning
/// [k, k + 1) with its name under the centre (no vertical grid lines), `y_desc` beside the y
/// axis and tick labels `label_px` high.
pub(super) fn category_axes(
    chart: &mut Chart,
    names: &[String],
    y_desc: &str,
    label_px: u32,
) -> Result<()> {
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(names.len() * 2 + 1)
        .x_label_formatter(&|x| category_label(names, *x))
        .y_desc(y_desc)
        .label_style(("sans-serif", label_px))
        .draw()
        .map_err(e)
}

/// Adds the legend entry `label`, a filled box of `color`, to `chart` (an empty series: the
/// bars it names are drawn on their own).
pub(super) fn legend_box(chart: &mut Chart, color: RGBAColor, label: String) -> Result<()> {
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (0.0, 0.0)],
            color.filled(),
        )))
        .map_err(e)?
        .label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    Ok(())
}
