//! A plotters backend wrapped around another one. The PNG backend ([`crate::bitmap`]) changes
//! how wide strokes are drawn and the SVG backend ([`crate::svg`]) how text is; everything else
//! they leave to plotters' own backend. A [`Layer`] over a backend `B` overrides only what it
//! draws itself; [`Layered`] makes the pair a [`DrawingBackend`] that passes every other call
//! to `B` unchanged.

use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};

/// What a drawing call on backend `B` returns.
pub(crate) type Drawn<B> = Result<(), DrawingErrorKind<<B as DrawingBackend>::ErrorType>>;

/// The calls a layer may draw itself, on top of `inner`; by default each goes to `inner`.
pub(crate) trait Layer<B: DrawingBackend> {
    fn draw_line<S: BackendStyle>(&mut self, inner: &mut B, from: BackendCoord, to: BackendCoord, style: &S) -> Drawn<B> {
        inner.draw_line(from, to, style)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, inner: &mut B, path: I, style: &S) -> Drawn<B> {
        inner.draw_path(path, style)
    }
    fn draw_text<TStyle: BackendTextStyle>(&mut self, inner: &mut B, text: &str, style: &TStyle, pos: BackendCoord) -> Drawn<B> {
        inner.draw_text(text, style, pos)
    }
}

/// Backend `B` with layer `L` on top.
pub(crate) struct Layered<B, L> {
    inner: B,
    layer: L,
}

impl<B: DrawingBackend, L: Layer<B>> Layered<B, L> {
    pub(crate) fn new(inner: B, layer: L) -> Self {
        Layered { inner, layer }
    }
}

impl<B: DrawingBackend, L: Layer<B>> DrawingBackend for Layered<B, L> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Drawn<B> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Drawn<B> {
        self.inner.present()
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Drawn<B> {
        self.inner.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> Drawn<B> {
        self.layer.draw_line(&mut self.inner, from, to, style)
    }
    fn draw_rect<S: BackendStyle>(&mut self, upper_left: BackendCoord, bottom_right: BackendCoord, style: &S, fill: bool) -> Drawn<B> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, path: I, style: &S) -> Drawn<B> {
        self.layer.draw_path(&mut self.inner, path, style)
    }
    fn draw_circle<S: BackendStyle>(&mut self, center: BackendCoord, radius: u32, style: &S, fill: bool) -> Drawn<B> {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, vert: I, style: &S) -> Drawn<B> {
        self.inner.fill_polygon(vert, style)
    }
    fn draw_text<TStyle: BackendTextStyle>(&mut self, text: &str, style: &TStyle, pos: BackendCoord) -> Drawn<B> {
        self.layer.draw_text(&mut self.inner, text, style, pos)
    }
    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Drawn<B> {
        self.inner.blit_bitmap(pos, size, src)
    }
}
