//! Every text a figure draws, with the pixel box it covers: a [`Recorder`] wraps a plotters
//! backend, draws through it unchanged and notes, for each `draw_text`, the box that the
//! backend's own text layout fills (the font's measured extent, moved by the anchor and turned
//! by the rotation exactly as plotters' default `draw_text` does). The figure test checks these
//! boxes pairwise and against the pixels of the PNG.

use plotters::prelude::DrawingBackend;
use plotters::style::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

/// The pixel box of one drawn text: `x0 <= x < x1`, `y0 <= y < y1`.
#[derive(Debug, Clone, PartialEq)]
pub struct TextBox {
    /// The text.
    pub text: String,
    /// Left edge [px].
    pub x0: i32,
    /// Top edge [px].
    pub y0: i32,
    /// Right edge, exclusive [px].
    pub x1: i32,
    /// Bottom edge, exclusive [px].
    pub y1: i32,
}

impl TextBox {
    /// Pixels of overlap with `other` along x and along y (0 when apart).
    pub fn overlap(&self, other: &TextBox) -> (i32, i32) {
        let dx = self.x1.min(other.x1) - self.x0.max(other.x0);
        let dy = self.y1.min(other.y1) - self.y0.max(other.y0);
        (dx.max(0), dy.max(0))
    }
}

/// A backend that draws through `inner` and records every text box.
pub struct Recorder<B> {
    inner: B,
    /// The texts drawn so far, in drawing order.
    pub boxes: Vec<TextBox>,
}

impl<B> Recorder<B> {
    /// Wraps `inner`.
    pub fn new(inner: B) -> Self {
        Self {
            inner,
            boxes: Vec::new(),
        }
    }
}

impl<B: DrawingBackend> DrawingBackend for Recorder<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha > 0.0
            && !text.trim().is_empty()
            && let Ok(((min_x, min_y), (max_x, max_y))) = style.layout_box(text)
        {
            // As plotters' default draw_text: a glyph pixel (x, y) of the layout lands at
            // pos + transform(x + dx - min_x, y + dy - min_y).
            let (w, h) = (max_x - min_x, max_y - min_y);
            let dx = match style.anchor().h_pos {
                HPos::Left => 0,
                HPos::Right => -w,
                HPos::Center => -w / 2,
            };
            let dy = match style.anchor().v_pos {
                VPos::Top => 0,
                VPos::Center => -h / 2,
                VPos::Bottom => -h,
            };
            let t = style.transform();
            let corners = [(dx, dy), (dx + w, dy + h)].map(|(u, v)| t.transform(u, v));
            let (ax, ay) = corners[0];
            let (bx, by) = corners[1];
            self.boxes.push(TextBox {
                text: text.to_owned(),
                x0: pos.0 + ax.min(bx),
                y0: pos.1 + ay.min(by),
                x1: pos.0 + ax.max(bx),
                y1: pos.1 + ay.max(by),
            });
        }
        self.inner.draw_text(text, style, pos)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        self.inner.estimate_text_size(text, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, (iw, ih), src)
    }
}
