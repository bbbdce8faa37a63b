//! PNG images as element values and masks: a world's environment, object
//! textures and object masks drawn in any image editor.
//!
//! An image is 8-bit grayscale or RGB, either with alpha. Row `r`, column `c`
//! is element `[r, c]` of a 2D grid. A colour pixel is seen by its luminance
//! `Y = (299 R + 587 G + 114 B + 500) / 1000` (ITU-R BT.601 weights, rounded
//! to the nearest integer in 0..=255); a gray level `g` is its own luminance.
//! As values `1..=V`, `g` becomes `1 + floor(g · V / 256)`, so the 256 levels
//! fall into V equal bins. As a mask, a pixel is the object when it is opaque
//! (alpha ≠ 0), or, in an image without alpha, when any channel is non-zero.
//!
//! ```
//! use umwelt_world::Image;
//! // A 1×3 RGB image: black, white, pure green.
//! let image = Image::from_pixels([1, 3], png::ColorType::Rgb, &[0, 0, 0, 255, 255, 255, 0, 255, 0]).unwrap();
//! assert_eq!(image.luminance(), [0, 255, 150]);
//! assert_eq!(image.values(10).values(), [1, 10, 6]);
//! assert_eq!(image.mask().values(), [0, 1, 1]);
//! ```

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use png::{BitDepth, ColorType, Transformations};

use crate::Grid;

/// Why an image cannot be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot read the image {path}: {reason}")]
pub struct ImageError {
    /// The image's path.
    pub path: String,
    /// Why.
    pub reason: String,
}

/// An 8-bit image as luminance and opacity.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    shape: [usize; 2],
    luminance: Vec<u8>,
    opaque: Vec<bool>,
}

/// The BT.601 luminance of an RGB pixel, rounded.
fn luminance(r: u8, g: u8, b: u8) -> u8 {
    let y = (299 * u32::from(r) + 587 * u32::from(g) + 114 * u32::from(b) + 500) / 1000;
    y as u8
}

impl Image {
    /// Reads an 8-bit grayscale or RGB PNG (with or without alpha).
    pub fn read(path: &Path) -> Result<Self, ImageError> {
        let error = |reason: String| ImageError {
            path: path.display().to_string(),
            reason,
        };
        let file = File::open(path).map_err(|e| error(e.to_string()))?;
        let mut decoder = png::Decoder::new(BufReader::new(file));
        decoder.set_transformations(Transformations::IDENTITY);
        let mut reader = decoder.read_info().map_err(|e| error(e.to_string()))?;
        let (color, depth) = reader.output_color_type();
        if depth != BitDepth::Eight {
            return Err(error(format!(
                "{}-bit samples; only 8-bit grayscale or RGB images are read",
                depth as u8
            )));
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| error("too large".into()))?;
        let mut pixels = vec![0; size];
        let info = reader
            .next_frame(&mut pixels)
            .map_err(|e| error(e.to_string()))?;
        let shape = [info.height as usize, info.width as usize];
        let row = info.line_size;
        let bytes = info.width as usize * color.samples();
        let packed: Vec<u8> = pixels
            .chunks(row)
            .take(shape[0])
            .flat_map(|line| &line[..bytes])
            .copied()
            .collect();
        Self::from_pixels(shape, color, &packed).map_err(error)
    }

    /// An image of `shape` (rows, columns) from 8-bit `pixels` of `color`, row-major.
    pub fn from_pixels(shape: [usize; 2], color: ColorType, pixels: &[u8]) -> Result<Self, String> {
        let samples = match color {
            ColorType::Grayscale | ColorType::GrayscaleAlpha | ColorType::Rgb | ColorType::Rgba => {
                color.samples()
            }
            ColorType::Indexed => {
                return Err(
                    "an indexed-colour image; only grayscale or RGB images are read".into(),
                );
            }
        };
        if shape.contains(&0) || pixels.len() != shape[0] * shape[1] * samples {
            return Err(format!(
                "{} bytes do not make a {}×{} image",
                pixels.len(),
                shape[0],
                shape[1]
            ));
        }
        let (luminance, opaque) = pixels
            .chunks(samples)
            .map(|p| match color {
                ColorType::Grayscale => (p[0], p[0] != 0),
                ColorType::GrayscaleAlpha => (p[0], p[1] != 0),
                ColorType::Rgb => (luminance(p[0], p[1], p[2]), p.iter().any(|&c| c != 0)),
                _ => (luminance(p[0], p[1], p[2]), p[3] != 0),
            })
            .unzip();
        Ok(Self {
            shape,
            luminance,
            opaque,
        })
    }

    /// Rows and columns.
    pub fn shape(&self) -> [usize; 2] {
        self.shape
    }

    /// Each pixel's luminance, row-major.
    pub fn luminance(&self) -> &[u8] {
        &self.luminance
    }

    /// The image as element values `1..=values`: `1 + floor(g · values / 256)`.
    pub fn values(&self, values: u8) -> Grid<2> {
        Grid::from_values(
            self.shape,
            self.luminance
                .iter()
                .map(|&g| 1 + (u16::from(g) * u16::from(values) / 256) as u8)
                .collect(),
        )
    }

    /// The image as a mask: 1 where the pixel is the object, 0 elsewhere.
    pub fn mask(&self) -> Grid<2> {
        Grid::from_values(
            self.shape,
            self.opaque.iter().map(|&o| u8::from(o)).collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(path: &Path, shape: [usize; 2], color: ColorType, depth: BitDepth, data: &[u8]) {
        let file = File::create(path).unwrap();
        let mut encoder = png::Encoder::new(file, shape[1] as u32, shape[0] as u32);
        encoder.set_color(color);
        encoder.set_depth(depth);
        if color == ColorType::Indexed {
            encoder.set_palette(vec![0, 0, 0, 255, 255, 255]);
        }
        encoder
            .write_header()
            .unwrap()
            .write_image_data(data)
            .unwrap();
    }

    #[test]
    fn gray_levels_fall_into_equal_bins() {
        let image =
            Image::from_pixels([1, 6], ColorType::Grayscale, &[0, 25, 26, 127, 128, 255]).unwrap();
        // 256 / 10 = 25.6 levels per value.
        assert_eq!(image.values(10).values(), [1, 1, 2, 5, 6, 10]);
        assert_eq!(image.values(2).values(), [1, 1, 1, 1, 2, 2]);
        assert_eq!(image.values(255).values()[5], 255);
    }

    #[test]
    fn reads_gray_rgb_and_alpha_and_refuses_other_depths() {
        let dir = std::env::temp_dir().join(format!("umwelt-image-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gray = dir.join("gray.png");
        write(
            &gray,
            [2, 3],
            ColorType::Grayscale,
            BitDepth::Eight,
            &[0, 1, 2, 3, 4, 255],
        );
        let image = Image::read(&gray).unwrap();
        assert_eq!(image.shape(), [2, 3]);
        assert_eq!(image.luminance(), [0, 1, 2, 3, 4, 255]);
        assert_eq!(image.mask().values(), [0, 1, 1, 1, 1, 1]);
        let rgba = dir.join("rgba.png");
        write(
            &rgba,
            [1, 2],
            ColorType::Rgba,
            BitDepth::Eight,
            &[255, 0, 0, 0, 0, 0, 255, 9],
        );
        let image = Image::read(&rgba).unwrap();
        assert_eq!(image.luminance(), [76, 29]);
        assert_eq!(image.mask().values(), [0, 1]);
        let deep = dir.join("deep.png");
        write(
            &deep,
            [1, 1],
            ColorType::Grayscale,
            BitDepth::Sixteen,
            &[1, 2],
        );
        let error = Image::read(&deep).unwrap_err().to_string();
        assert!(error.contains("16-bit samples"), "{error}");
        let indexed = dir.join("indexed.png");
        write(&indexed, [1, 1], ColorType::Indexed, BitDepth::Eight, &[1]);
        let error = Image::read(&indexed).unwrap_err().to_string();
        assert!(error.contains("indexed"), "{error}");
        std::fs::write(dir.join("text.png"), "not a png").unwrap();
        let error = Image::read(&dir.join("text.png")).unwrap_err();
        assert!(error.path.ends_with("text.png"), "{error}");
        assert!(Image::read(&dir.join("missing.png")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
