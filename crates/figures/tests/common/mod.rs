//! What the integration tests share: decoding the PNGs the figures return, and a one-panel
//! heatmap.

#![allow(dead_code)] // each test file uses its own part

use ndarray::Array2;
use umwelt_figures::{FigureError, Heatmap, HeatmapPanel, Rgb, heatmap};

/// A decoded RGB image.
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

impl Image {
    pub fn decode(png: Result<Vec<u8>, FigureError>) -> Image {
        let decoder = png::Decoder::new(std::io::Cursor::new(png.unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        pixels.truncate(info.buffer_size());
        Image {
            width: info.width as usize,
            height: info.height as usize,
            pixels,
        }
    }
    pub fn at(&self, x: usize, y: usize) -> Rgb {
        let i = (y * self.width + x) * 3;
        Rgb(self.pixels[i], self.pixels[i + 1], self.pixels[i + 2])
    }
    pub fn count(&self, color: Rgb) -> usize {
        self.pixels
            .chunks(3)
            .filter(|p| Rgb(p[0], p[1], p[2]) == color)
            .count()
    }
    /// The number of pixels of `color` in row `y`.
    pub fn count_row(&self, y: usize, color: Rgb) -> usize {
        (0..self.width).filter(|&x| self.at(x, y) == color).count()
    }
    /// The first pixel of `color` in reading order.
    pub fn find(&self, color: Rgb) -> Option<(usize, usize)> {
        let i = self
            .pixels
            .chunks(3)
            .position(|p| Rgb(p[0], p[1], p[2]) == color)?;
        Some((i % self.width, i / self.width))
    }
    /// The cell area of a single-panel matrix figure whose top-left cell has colour `first`:
    /// from that cell's first pixel right and down to the frame.
    pub fn raster(&self, first: Rgb) -> (usize, usize, usize, usize) {
        const FRAME: Rgb = Rgb(30, 30, 30);
        let (x0, y0) = self.find(first).expect("top-left cell colour present");
        let w = (x0..self.width)
            .take_while(|&x| self.at(x, y0) != FRAME)
            .count();
        let h = (y0..self.height)
            .take_while(|&y| self.at(x0, y) != FRAME)
            .count();
        (x0, y0, w, h)
    }
}

pub fn cell_center(
    (x0, y0, w, h): (usize, usize, usize, usize),
    (rows, cols): (usize, usize),
    (i, j): (usize, usize),
) -> (usize, usize) {
    (
        x0 + (2 * j + 1) * w / (2 * cols),
        y0 + (2 * i + 1) * h / (2 * rows),
    )
}

/// `fig` with `m` as its one panel, with `boundaries`.
pub fn one(m: &Array2<f64>, boundaries: &[usize], fig: Heatmap) -> Result<Vec<u8>, FigureError> {
    let panel = HeatmapPanel {
        boundaries,
        ..HeatmapPanel::new(m.view())
    };
    heatmap(&Heatmap {
        panels: &[panel],
        ..fig
    })
}
