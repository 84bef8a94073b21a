//! The page of a figure: the [`Figure`] trait, writing SVG and PNG ([`save`]), the bundled
//! fonts, the title band and the colours.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::PlotError;
use super::text_boxes::{Recorder, TextBox};
use crate::dataset::output::{OutputError, write_atomic};

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Registers the bundled font as plotters' `sans-serif`, once per process.
fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Both are valid TrueType files shipped by the dejavu crate.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Draws `fig` into an RGB buffer (3 bytes a pixel, rows top to bottom) and returns it with
/// every text box drawn.
pub(crate) fn render_rgb(
    fig: &impl Figure,
) -> Result<(Vec<u8>, Vec<TextBox>), Box<dyn std::error::Error + Send + Sync>> {
    register_fonts();
    let (w, h) = fig.size();
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    let backend = std::rc::Rc::new(std::cell::RefCell::new(Recorder::new(
        BitMapBackend::with_buffer(&mut rgb, (w, h)),
    )));
    {
        let root = DrawingArea::from(&backend);
        root.fill(&WHITE)?;
        fig.draw(&root)?;
        root.present()?;
    }
    let boxes = std::mem::take(&mut backend.borrow_mut().boxes);
    drop(backend);
    Ok((rgb, boxes))
}

/// Writes `fig` as `dir/stem.svg` and `dir/stem.png`; returns both paths.
pub(crate) fn save(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    register_fonts();
    std::fs::create_dir_all(dir)
        .map_err(OutputError::fs("create the folder of the figures", dir))?;
    let (w, h) = fig.size();
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let draw_err = |path: &Path| {
        let path = path.to_owned();
        move |e: Box<dyn std::error::Error + Send + Sync>| PlotError::Draw {
            path,
            message: e.to_string(),
        }
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        let r: DrawResult = (|| {
            root.fill(&WHITE)?;
            fig.draw(&root)?;
            root.present()?;
            Ok(())
        })();
        r.map_err(draw_err(&svg_path))?;
    }
    write_atomic(&svg_path, svg.as_bytes())?;

    let (rgb, _) = render_rgb(fig).map_err(draw_err(&png_path))?;
    let png_err = |e: png::EncodingError| PlotError::Png {
        path: png_path.clone(),
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        let mut writer = enc.write_header().map_err(png_err)?;
        writer.write_image_data(&rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)?;
    }
    write_atomic(&png_path, &bytes)?;
    Ok(vec![svg_path, png_path])
}

/// Colours of the four wheels and of curves (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Fill of flight intervals.
pub(crate) const FLIGHT: RGBColor = RGBColor(255, 205, 150);
/// Colour of cells without loss of contact in heat maps.
pub(crate) const NO_FLIGHT: RGBColor = RGBColor(225, 225, 225);

/// How many colours [`colour`] cycles through.
pub(crate) const COLOURS: usize = PALETTE.len();

/// The colour of series `i`, cycling through the palette.
pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

pub(crate) fn title_font(size: u32) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::SansSerif,
        f64::from(size),
        FontStyle::Bold,
    ))
}

pub(crate) fn text_font(size: u32) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::SansSerif,
        f64::from(size),
        FontStyle::Normal,
    ))
}

/// `text` broken at spaces into lines no wider than `max_px` in `style` (a word longer than
/// the width stays whole on its own line).
pub(crate) fn wrap(text: &str, style: &TextStyle, max_px: u32) -> Vec<String> {
    let width = |s: &str| style.font.box_size(s).map_or(8 * s.len() as u32, |b| b.0);
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let candidate = if line.is_empty() {
            word.to_owned()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && width(&candidate) > max_px {
            lines.push(std::mem::take(&mut line));
            line = word.to_owned();
        } else {
            line = candidate;
        }
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// The title lines wrapped to a figure `width` px wide: the first in the title font, the
/// others in the text font.
fn wrapped_title(lines: &[String], width: u32) -> Vec<(String, bool)> {
    let max = width.saturating_sub(28);
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let style = if i == 0 {
            title_font(21)
        } else {
            text_font(16)
        };
        out.extend(wrap(line, &style, max).into_iter().map(|l| (l, i == 0)));
    }
    out
}

/// Height of the title band of `lines` on a figure `width` px wide [px].
pub(crate) fn title_height(lines: &[String], width: u32) -> u32 {
    14 + 26 * wrapped_title(lines, width).len() as u32
}

/// Splits `root` into a title band of `lines` (wrapped to the width) and the rest; draws
/// the lines.
pub(crate) fn with_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    lines: &[String],
) -> Result<DrawingArea<DB, Shift>, Box<dyn std::error::Error + Send + Sync>>
where
    DB::ErrorType: 'static,
{
    let (w, _) = root.dim_in_pixel();
    let wrapped = wrapped_title(lines, w);
    let band = 14 + 26 * wrapped.len() as u32;
    let (top, rest) = root.split_vertically(band);
    for (i, (line, first)) in wrapped.iter().enumerate() {
        let style = if *first {
            title_font(21)
        } else {
            text_font(16)
        };
        top.draw(&Text::new(line.clone(), (14, 10 + 26 * i as i32), style))?;
    }
    Ok(rest)
}
