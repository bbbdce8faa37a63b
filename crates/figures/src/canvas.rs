//! An RGB raster with the few anti-aliased primitives the figures need.
//!
//! Coordinates are in pixels, `x` to the right and `y` down; pixel `(x, y)` covers the unit
//! square `[x, x + 1) × [y, y + 1)`, so its centre is at `(x + 0.5, y + 0.5)`. Every primitive
//! clips silently at the canvas edge.

/// A colour in sRGB, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Pure white.
    pub const WHITE: Rgb = Rgb(255, 255, 255);
    /// Pure black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);

    /// A neutral grey of the given level.
    pub const fn grey(level: u8) -> Rgb {
        Rgb(level, level, level)
    }

    /// Linear interpolation in sRGB between `self` (at `t = 0`) and `other` (at `t = 1`);
    /// `t` is clamped to `[0, 1]`.
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let t = t.clamp(0.0, 1.0);
        let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * t).round() as u8;
        Rgb(
            mix(self.0, other.0),
            mix(self.1, other.1),
            mix(self.2, other.2),
        )
    }
}

/// An axis-aligned rectangle in pixels: `[x, x + w) × [y, y + h)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Rect {
    pub fn right(&self) -> f64 {
        self.x + self.w
    }
    pub fn bottom(&self) -> f64 {
        self.y + self.h
    }
    pub fn center_x(&self) -> f64 {
        self.x + self.w / 2.0
    }
    pub fn center_y(&self) -> f64 {
        self.y + self.h / 2.0
    }
}

/// An 8-bit RGB image held in memory.
pub(crate) struct Canvas {
    width: u32,
    height: u32,
    pixels: Vec<u8>,
    /// Drawing is limited to `[x0, x1) × [y0, y1)` when set.
    clip: Option<(i64, i64, i64, i64)>,
}

impl Canvas {
    /// A canvas of `width × height` pixels filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        let mut pixels = Vec::with_capacity(width as usize * height as usize * 3);
        for _ in 0..width as usize * height as usize {
            pixels.extend_from_slice(&[background.0, background.1, background.2]);
        }
        Canvas {
            width,
            height,
            pixels,
            clip: None,
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The raw pixels, row-major, 3 bytes per pixel.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// Limits drawing to the pixels whose centres lie in `rect`, or lifts the limit (`None`).
    pub fn set_clip(&mut self, rect: Option<Rect>) {
        self.clip = rect.map(|r| {
            (
                r.x.round() as i64,
                r.y.round() as i64,
                r.right().round() as i64,
                r.bottom().round() as i64,
            )
        });
    }

    fn index(&self, x: i64, y: i64) -> Option<usize> {
        let inside = x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height);
        let clipped = self
            .clip
            .is_some_and(|(x0, y0, x1, y1)| x < x0 || y < y0 || x >= x1 || y >= y1);
        (inside && !clipped).then(|| (y as usize * self.width as usize + x as usize) * 3)
    }

    /// Blends `color` over pixel `(x, y)` with opacity `alpha` in `[0, 1]`.
    pub fn blend(&mut self, x: i64, y: i64, color: Rgb, alpha: f64) {
        if alpha <= 0.0 {
            return;
        }
        if let Some(i) = self.index(x, y) {
            let old = Rgb(self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]);
            let new = old.lerp(color, alpha);
            self.pixels[i..i + 3].copy_from_slice(&[new.0, new.1, new.2]);
        }
    }

    /// Fills the pixels whose centres lie inside `rect` with `color` at opacity `alpha`.
    pub fn fill_rect(&mut self, rect: Rect, color: Rgb, alpha: f64) {
        let x0 = rect.x.round() as i64;
        let x1 = rect.right().round() as i64;
        let y0 = rect.y.round() as i64;
        let y1 = rect.bottom().round() as i64;
        for y in y0.max(0)..y1.min(i64::from(self.height)) {
            for x in x0.max(0)..x1.min(i64::from(self.width)) {
                self.blend(x, y, color, alpha);
            }
        }
    }

    /// Draws the outline of `rect` as a crisp line `width` pixels thick, inside the rectangle.
    pub fn stroke_rect(&mut self, rect: Rect, color: Rgb, width: f64) {
        let Rect { x, y, w, h } = rect;
        self.fill_rect(Rect { x, y, w, h: width }, color, 1.0);
        self.fill_rect(
            Rect {
                x,
                y: y + h - width,
                w,
                h: width,
            },
            color,
            1.0,
        );
        self.fill_rect(Rect { x, y, w: width, h }, color, 1.0);
        self.fill_rect(
            Rect {
                x: x + w - width,
                y,
                w: width,
                h,
            },
            color,
            1.0,
        );
    }

    /// Draws an anti-aliased segment with round caps, `width` pixels thick.
    pub fn line(&mut self, from: (f64, f64), to: (f64, f64), width: f64, color: Rgb) {
        let half = width / 2.0;
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        let len2 = dx * dx + dy * dy;
        let x0 = (from.0.min(to.0) - half - 1.0).floor() as i64;
        let x1 = (from.0.max(to.0) + half + 1.0).ceil() as i64;
        let y0 = (from.1.min(to.1) - half - 1.0).floor() as i64;
        let y1 = (from.1.max(to.1) + half + 1.0).ceil() as i64;
        for y in y0.max(0)..y1.min(i64::from(self.height)) {
            for x in x0.max(0)..x1.min(i64::from(self.width)) {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - from.0) * dx + (py - from.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let dist = (px - from.0 - t * dx).hypot(py - from.1 - t * dy);
                self.blend(x, y, color, (half + 0.5 - dist).clamp(0.0, 1.0));
            }
        }
    }

    /// Draws an anti-aliased disc of radius `radius` centred on `center`.
    pub fn disc(&mut self, center: (f64, f64), radius: f64, color: Rgb) {
        self.line(center, center, 2.0 * radius, color);
    }

    /// Fills, column by column, the area between two curves sampled at increasing `xs`:
    /// `top[i]` and `bottom[i]` are the pixel rows of the curves at `xs[i]`, linearly
    /// interpolated in between; the ends of each column span are anti-aliased.
    pub fn fill_between(
        &mut self,
        xs: &[f64],
        top: &[f64],
        bottom: &[f64],
        color: Rgb,
        alpha: f64,
    ) {
        let (Some(&first), Some(&last)) = (xs.first(), xs.last()) else {
            return;
        };
        let mut segment = 0;
        for x in first.round() as i64..last.round() as i64 {
            let cx = x as f64 + 0.5;
            while segment + 2 < xs.len() && xs[segment + 1] < cx {
                segment += 1;
            }
            let (xa, xb) = (xs[segment], xs[(segment + 1).min(xs.len() - 1)]);
            let t = if xb > xa {
                ((cx - xa) / (xb - xa)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let at = |v: &[f64]| v[segment] + (v[(segment + 1).min(v.len() - 1)] - v[segment]) * t;
            let (lo, hi) = {
                let (a, b) = (at(top), at(bottom));
                (a.min(b), a.max(b))
            };
            for y in lo.floor() as i64..hi.ceil() as i64 {
                let coverage = (hi.min(y as f64 + 1.0) - lo.max(y as f64)).clamp(0.0, 1.0);
                self.blend(x, y, color, alpha * coverage);
            }
        }
    }

    /// Copies the pixel colours of a `w × h` block produced by `color_at(col, row)` to the
    /// canvas with its top-left corner at pixel `(x0, y0)`.
    pub fn paint_block(
        &mut self,
        x0: i64,
        y0: i64,
        w: u32,
        h: u32,
        color_at: impl Fn(u32, u32) -> Rgb,
    ) {
        for row in 0..h {
            for col in 0..w {
                if let Some(i) = self.index(x0 + i64::from(col), y0 + i64::from(row)) {
                    let c = color_at(col, row);
                    self.pixels[i..i + 3].copy_from_slice(&[c.0, c.1, c.2]);
                }
            }
        }
    }

    /// The colour of pixel `(x, y)`, if it lies on the canvas.
    #[cfg(test)]
    pub fn get(&self, x: i64, y: i64) -> Option<Rgb> {
        self.index(x, y)
            .map(|i| Rgb(self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lerp_endpoints_and_clamp() {
        let (a, b) = (Rgb(0, 100, 200), Rgb(200, 100, 0));
        assert_eq!(a.lerp(b, 0.0), a);
        assert_eq!(a.lerp(b, 1.0), b);
        assert_eq!(a.lerp(b, 0.5), Rgb(100, 100, 100));
        assert_eq!(a.lerp(b, -3.0), a);
        assert_eq!(a.lerp(b, 7.0), b);
    }

    #[test]
    fn fill_rect_clips_and_covers_pixel_centres() {
        let mut c = Canvas::new(4, 3, Rgb::WHITE);
        c.fill_rect(
            Rect {
                x: 1.0,
                y: 1.0,
                w: 10.0,
                h: 1.0,
            },
            Rgb::BLACK,
            1.0,
        );
        assert_eq!(c.get(0, 1), Some(Rgb::WHITE));
        assert_eq!(c.get(1, 1), Some(Rgb::BLACK));
        assert_eq!(c.get(3, 1), Some(Rgb::BLACK));
        assert_eq!(c.get(1, 0), Some(Rgb::WHITE));
        assert_eq!(c.get(1, 2), Some(Rgb::WHITE));
    }

    #[test]
    fn clip_limits_drawing() {
        let mut c = Canvas::new(10, 10, Rgb::WHITE);
        c.set_clip(Some(Rect {
            x: 2.0,
            y: 2.0,
            w: 3.0,
            h: 3.0,
        }));
        c.fill_rect(
            Rect {
                x: 0.0,
                y: 0.0,
                w: 10.0,
                h: 10.0,
            },
            Rgb::BLACK,
            1.0,
        );
        c.set_clip(None);
        assert_eq!(c.get(1, 3), Some(Rgb::WHITE));
        assert_eq!(c.get(2, 2), Some(Rgb::BLACK));
        assert_eq!(c.get(4, 4), Some(Rgb::BLACK));
        assert_eq!(c.get(5, 4), Some(Rgb::WHITE));
    }

    #[test]
    fn line_covers_its_middle_and_not_far_pixels() {
        let mut c = Canvas::new(20, 20, Rgb::WHITE);
        c.line((2.0, 10.0), (18.0, 10.0), 2.0, Rgb::BLACK);
        assert_eq!(c.get(10, 9), Some(Rgb::BLACK));
        assert_eq!(c.get(10, 10), Some(Rgb::BLACK));
        assert_eq!(c.get(10, 5), Some(Rgb::WHITE));
    }

    #[test]
    fn fill_between_fills_only_between_the_curves() {
        let mut c = Canvas::new(10, 10, Rgb::WHITE);
        c.fill_between(&[0.0, 10.0], &[2.0, 2.0], &[6.0, 6.0], Rgb::BLACK, 1.0);
        assert_eq!(c.get(5, 1), Some(Rgb::WHITE));
        assert_eq!(c.get(5, 2), Some(Rgb::BLACK));
        assert_eq!(c.get(5, 5), Some(Rgb::BLACK));
        assert_eq!(c.get(5, 6), Some(Rgb::WHITE));
    }
}
