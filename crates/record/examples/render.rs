//! Draws what Foxglove's layout (`data/foxglove/umwelt-layout.json`) shows of
//! one scene of a log, from the log alone: the `/scene/image`
//! (`foxglove.RawImage`) with its `/scene/annotations`
//! (`foxglove.ImageAnnotations`: salient positions in yellow, object boxes in
//! their colours) drawn over it, and below it the Plot panel of
//! `/scene/stats` (valid triplets in white, salient readings in yellow,
//! objects moved in red, each scaled to its maximum after scene 0) with the
//! scene marked in blue.
//!
//! `cargo run --release -p umwelt-record --example render -- LOG.mcap SCENE OUT.png`

use std::collections::BTreeMap;

use prost::Message as _;
use umwelt_record::foxglove::{Color, ImageAnnotations, RawImage, points_type};
use umwelt_record::schema::SceneStats;

/// Pixels per image pixel.
const SCALE: usize = 8;
/// Height of the plot strip.
const PLOT: usize = 160;

/// One plotted field of `/scene/stats`.
type Count = fn(&SceneStats) -> u32;

struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn set(&mut self, x: i64, y: i64, [r, g, b]: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let at = 3 * (y as usize * self.width + x as usize);
            self.rgb[at..at + 3].copy_from_slice(&[r, g, b]);
        }
    }

    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), colour: [u8; 3], width: i64) {
        let steps = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            for dx in 0..width {
                for dy in 0..width {
                    self.set(x as i64 + dx - width / 2, y as i64 + dy - width / 2, colour);
                }
            }
        }
    }
}

fn rgb(c: Option<Color>) -> [u8; 3] {
    let c = c.unwrap_or(Color {
        r: 1.0,
        g: 1.0,
        b: 1.0,
        a: 1.0,
    });
    [c.r, c.g, c.b].map(|v| (v * 255.0).round() as u8)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [log, scene, out] = args.as_slice() else {
        return Err("usage: render LOG.mcap SCENE OUT.png".into());
    };
    let scene: u32 = scene.parse()?;
    let bytes = std::fs::read(log)?;
    let (mut image, mut annotations, mut stats) = (None, None, BTreeMap::new());
    for message in mcap::MessageStream::new(&bytes)? {
        let message = message?;
        let data = message.data.as_ref();
        match message.channel.topic.as_str() {
            "/scene/image" if message.sequence == scene => image = Some(RawImage::decode(data)?),
            "/scene/annotations" if message.sequence == scene => {
                annotations = Some(ImageAnnotations::decode(data)?);
            }
            "/scene/stats" => {
                let s = SceneStats::decode(data)?;
                stats.insert(s.index, s);
            }
            _ => {}
        }
    }
    let (image, annotations) = (
        image.ok_or("no /scene/image of that scene")?,
        annotations.ok_or("no /scene/annotations of that scene")?,
    );
    let (w, h) = (image.width as usize, image.height as usize);
    let width = w * SCALE;
    let top = h * SCALE;
    let mut canvas = Canvas {
        width,
        height: top + PLOT,
        rgb: vec![24; 3 * width * (top + PLOT)],
    };
    for y in 0..top {
        for x in 0..width {
            let v = image.data[(y / SCALE) * image.step as usize + x / SCALE];
            canvas.set(x as i64, y as i64, [v, v, v]);
        }
    }
    let at = |p: &umwelt_record::foxglove::Point2| (p.x * SCALE as f64, p.y * SCALE as f64);
    for annotation in &annotations.points {
        let colour = rgb(annotation.outline_color);
        match annotation.r#type {
            points_type::POINTS => {
                for p in &annotation.points {
                    let (x, y) = at(p);
                    canvas.line((x - 2.0, y), (x + 2.0, y), colour, 3);
                }
            }
            points_type::LINE_LOOP => {
                let n = annotation.points.len();
                for k in 0..n {
                    let (a, b) = (&annotation.points[k], &annotation.points[(k + 1) % n]);
                    canvas.line(at(a), at(b), colour, 2);
                }
            }
            other => return Err(format!("annotation type {other}").into()),
        }
    }
    // The plot strip: each count against the scene index, scaled to its maximum.
    let scenes = stats.len().max(2);
    let x_of = |k: usize| 8.0 + (width as f64 - 16.0) * k as f64 / (scenes - 1) as f64;
    let series: [(Count, [u8; 3]); 3] = [
        (|s| s.valid_triplets, [240, 240, 240]),
        (|s| s.salient_readings, [255, 217, 0]),
        (|s| s.objects_moved, [230, 77, 61]),
    ];
    for (value, colour) in series {
        // Scaled to the maximum after scene 0 (whose memory is all valid), clipped.
        let max = stats.values().skip(1).map(value).max().unwrap_or(1).max(1) as f64;
        let y_of =
            |v: u32| (top + PLOT - 10) as f64 - (PLOT - 20) as f64 * (f64::from(v) / max).min(1.0);
        let points: Vec<(f64, f64)> = stats
            .values()
            .enumerate()
            .map(|(k, s)| (x_of(k), y_of(value(s))))
            .collect();
        for pair in points.windows(2) {
            canvas.line(pair[0], pair[1], colour, 1);
        }
    }
    let marker = x_of(scene as usize);
    canvas.line(
        (marker, top as f64 + 4.0),
        (marker, (top + PLOT) as f64 - 4.0),
        [80, 160, 255],
        1,
    );
    let file = std::io::BufWriter::new(std::fs::File::create(out)?);
    let mut encoder = png::Encoder::new(file, width as u32, (top + PLOT) as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&canvas.rgb)?;
    Ok(())
}
