//! PNG figures like the paper's Fig. 3: the layers x time d_t heatmap (left) and the per-layer
//! d_t lines with their across-layer median and event lines (right). A small RGB canvas with a
//! built-in 5 x 7 pixel font, written with the `png` crate (no plotting dependency).

use anyhow::{Context, Result};
use std::path::Path;

/// An RGB8 canvas.
pub struct Canvas {
    /// Width (px).
    pub w: usize,
    /// Height (px).
    pub h: usize,
    /// Row-major RGB bytes.
    pub data: Vec<u8>,
}

type Rgb = [u8; 3];

/// 5 x 7 glyphs, one byte per row, bit 4 = leftmost pixel.
const FONT: &[(char, [u8; 7])] = &[
    ('A', [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11]),
    ('B', [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E]),
    ('C', [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E]),
    ('D', [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E]),
    ('E', [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F]),
    ('F', [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10]),
    ('G', [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F]),
    ('H', [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11]),
    ('I', [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E]),
    ('J', [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C]),
    ('K', [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11]),
    ('L', [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F]),
    ('M', [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11]),
    ('N', [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11]),
    ('O', [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E]),
    ('P', [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10]),
    ('Q', [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D]),
    ('R', [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11]),
    ('S', [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E]),
    ('T', [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04]),
    ('U', [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E]),
    ('V', [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04]),
    ('W', [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A]),
    ('X', [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11]),
    ('Y', [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04]),
    ('Z', [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F]),
    ('0', [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E]),
    ('1', [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E]),
    ('2', [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F]),
    ('3', [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E]),
    ('4', [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02]),
    ('5', [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E]),
    ('6', [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E]),
    ('7', [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08]),
    ('8', [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E]),
    ('9', [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C]),
    ('.', [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C]),
    (',', [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08]),
    ('-', [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00]),
    ('_', [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F]),
    (':', [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00]),
    ('/', [0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10]),
    ('(', [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02]),
    (')', [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08]),
    ('%', [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03]),
    ('=', [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00]),
    ('+', [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00]),
    ('@', [0x0E, 0x11, 0x17, 0x15, 0x17, 0x10, 0x0E]),
];

fn glyph(c: char) -> Option<[u8; 7]> {
    let c = c.to_ascii_uppercase();
    FONT.iter().find(|(g, _)| *g == c).map(|(_, b)| *b)
}

impl Canvas {
    /// A white canvas.
    pub fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            data: vec![255; w * h * 3],
        }
    }

    /// Sets one pixel (ignored outside).
    pub fn px(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.data[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Fills a rectangle.
    pub fn rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.px(xx, yy, c);
            }
        }
    }

    /// A line of width `t` px; `dash` > 0 draws dashes of that length.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), t: i64, c: Rgb, dash: usize) {
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            if dash > 0 && (i / dash) % 2 == 1 {
                continue;
            }
            let f = i as f64 / n as f64;
            let x = (a.0 + f * (b.0 - a.0)).round() as i64;
            let y = (a.1 + f * (b.1 - a.1)).round() as i64;
            self.rect(x - t / 2, y - t / 2, t, t, c);
        }
    }

    /// Text with the built-in font (upper case), `scale` px per font pixel; returns its width.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb) -> i64 {
        let mut cx = x;
        for ch in s.chars() {
            if let Some(g) = glyph(ch) {
                for (r, bits) in g.iter().enumerate() {
                    for col in 0..5 {
                        if bits >> (4 - col) & 1 == 1 {
                            self.rect(cx + col * scale, y + r as i64 * scale, scale, scale, c);
                        }
                    }
                }
            }
            cx += 6 * scale;
        }
        cx - x
    }

    /// Width of `s` in px at `scale`.
    pub fn text_width(s: &str, scale: i64) -> i64 {
        s.chars().count() as i64 * 6 * scale
    }

    /// Writes the canvas as an 8-bit RGB PNG (temp file, then rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        let tmp = path.with_extension("png.tmp");
        {
            let f = std::fs::File::create(&tmp)
                .with_context(|| format!("creating {}", tmp.display()))?;
            let mut enc =
                png::Encoder::new(std::io::BufWriter::new(f), self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header()?;
            w.write_image_data(&self.data)?;
            w.finish()?;
        }
        std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
    }
}

/// Viridis-like colour map on [0, 1].
pub fn colormap(v: f64) -> Rgb {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = v * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let mut out = [0u8; 3];
    for k in 0..3 {
        out[k] = (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8;
    }
    out
}

/// A distinct colour for series `i` of `n` (hue wheel, muted).
fn series_color(i: usize, n: usize) -> Rgb {
    let h = i as f64 / n.max(1) as f64 * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let m = |c: f64| (90.0 + 140.0 * c) as u8;
    [m(r), m(g), m(b)]
}

/// An event line in the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct EventMark {
    /// Position on the time axis.
    pub t: f64,
    /// Kind (`grasp`, `release`, `place`, `drop`, `gripper_close`, `gripper_open`).
    pub kind: String,
}

fn event_style(kind: &str) -> (Rgb, usize, i64) {
    match kind {
        "grasp" => ([20, 150, 50], 0, 2),
        "release" => ([210, 40, 40], 0, 2),
        "place" => ([40, 70, 220], 0, 2),
        "drop" => ([120, 120, 120], 0, 2),
        _ => ([150, 150, 150], 4, 1),
    }
}

/// What a Fig. 3-style figure shows.
pub struct Fig3<'a> {
    /// Title line.
    pub title: &'a str,
    /// Label of the time axis.
    pub axis: &'a str,
    /// Layer names (rows of the heatmap).
    pub layers: &'a [String],
    /// `d[layer][t]`, NaN where undefined.
    pub d: &'a [Vec<f64>],
    /// Events on the time axis.
    pub events: &'a [EventMark],
}

/// Draws the figure: heatmap left, lines + median + events right.
pub fn fig3(f: &Fig3) -> Canvas {
    let (w, h) = (1400usize, 600usize);
    let mut c = Canvas::new(w, h);
    let black = [0, 0, 0];
    let grey = [110, 110, 110];
    c.text(20, 12, f.title, 2, black);
    let nl = f.layers.len().max(1);
    let nt = f.d.first().map(|r| r.len()).unwrap_or(0).max(1);
    let vmax =
        f.d.iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-9);
    // Heatmap.
    let (hx, hy, hw, hh) = (130i64, 60i64, 470i64, 470i64);
    for (l, row) in f.d.iter().enumerate() {
        let y0 = hy + (l as i64 * hh) / nl as i64;
        let y1 = hy + ((l as i64 + 1) * hh) / nl as i64;
        for (t, v) in row.iter().enumerate() {
            let x0 = hx + (t as i64 * hw) / nt as i64;
            let x1 = hx + ((t as i64 + 1) * hw) / nt as i64;
            let col = if v.is_finite() {
                colormap(v / vmax)
            } else {
                [225, 225, 225]
            };
            c.rect(x0, y0, (x1 - x0).max(1), (y1 - y0).max(1), col);
        }
    }
    let label_every = (nl / 24).max(1);
    for (l, name) in f.layers.iter().enumerate().step_by(label_every) {
        let y = hy + (l as i64 * hh) / nl as i64 + (hh / nl as i64) / 2 - 3;
        let tw = Canvas::text_width(name, 1);
        c.text(hx - 6 - tw, y, name, 1, black);
    }
    for e in f.events {
        let (col, dash, _) = event_style(&e.kind);
        let x = hx as f64 + (e.t + 0.5) / nt as f64 * hw as f64;
        c.line(
            (x, (hy + hh) as f64),
            (x, (hy + hh + 8) as f64),
            2,
            col,
            dash,
        );
    }
    axis_ticks(&mut c, hx, hy + hh, hw, nt as f64, f.axis);
    c.text(hx, hy - 14, "D_T: LAYERS X TIME", 1, black);
    // Colour bar.
    let (bx, by) = (hx + hw + 12, hy);
    for i in 0..hh {
        let v = 1.0 - i as f64 / hh as f64;
        c.rect(bx, by + i, 12, 1, colormap(v));
    }
    c.text(bx + 16, by, &format!("{vmax:.2e}"), 1, black);
    c.text(bx + 16, by + hh - 7, "0", 1, black);
    // Lines.
    let (lx, ly, lw, lh) = (780i64, 60i64, 580i64, 470i64);
    c.rect(lx, ly + lh, lw, 1, black);
    c.rect(lx, ly, 1, lh, black);
    let xp = |t: f64| lx as f64 + (t + 0.5) / nt as f64 * lw as f64;
    let yp = |v: f64| (ly + lh) as f64 - v / (vmax * 1.05) * lh as f64;
    for e in f.events {
        let (col, dash, t) = event_style(&e.kind);
        let x = xp(e.t);
        c.line((x, ly as f64), (x, (ly + lh) as f64), t, col, dash);
    }
    for (l, row) in f.d.iter().enumerate() {
        polyline(&mut c, row, &xp, &yp, 1, series_color(l, nl));
    }
    let median: Vec<f64> = (0..nt)
        .map(|t| {
            let col: Vec<f32> =
                f.d.iter()
                    .filter_map(|r| r.get(t).copied())
                    .filter(|v| v.is_finite())
                    .map(|v| v as f32)
                    .collect();
            super::median(&col).unwrap_or(f64::NAN)
        })
        .collect();
    polyline(&mut c, &median, &xp, &yp, 3, black);
    axis_ticks(&mut c, lx, ly + lh, lw, nt as f64, f.axis);
    for i in 0..=4 {
        let v = vmax * 1.05 * i as f64 / 4.0;
        let y = yp(v) as i64;
        c.rect(lx - 4, y, 4, 1, black);
        let s = format!("{v:.1e}");
        c.text(lx - 8 - Canvas::text_width(&s, 1), y - 3, &s, 1, grey);
    }
    c.text(lx, ly - 14, "PER-LAYER D_T, MEDIAN (BLACK)", 1, black);
    // Legend.
    let mut x = lx;
    let y = ly + lh + 36;
    for kind in ["grasp", "release", "place", "drop", "gripper"] {
        let (col, dash, t) = event_style(kind);
        c.line(
            (x as f64, y as f64 + 3.0),
            (x as f64 + 20.0, y as f64 + 3.0),
            t.max(2),
            col,
            dash,
        );
        x += 26;
        let label = if kind == "gripper" {
            "gripper transition"
        } else {
            kind
        };
        x += c.text(x, y, label, 1, black) + 16;
    }
    c
}

fn polyline(
    c: &mut Canvas,
    v: &[f64],
    xp: &dyn Fn(f64) -> f64,
    yp: &dyn Fn(f64) -> f64,
    t: i64,
    col: Rgb,
) {
    let mut prev: Option<(f64, f64)> = None;
    for (i, &y) in v.iter().enumerate() {
        if !y.is_finite() {
            prev = None;
            continue;
        }
        let p = (xp(i as f64), yp(y));
        match prev {
            Some(q) => c.line(q, p, t, col, 0),
            None => c.rect(p.0 as i64 - t / 2, p.1 as i64 - t / 2, t, t, col),
        }
        prev = Some(p);
    }
}

fn axis_ticks(c: &mut Canvas, x: i64, y: i64, w: i64, n: f64, label: &str) {
    let step = ((n / 8.0).ceil() as usize).max(1);
    let mut t = 0usize;
    while (t as f64) < n {
        let px = x + ((t as f64 + 0.5) / n * w as f64) as i64;
        c.rect(px, y, 1, 4, [0, 0, 0]);
        let s = t.to_string();
        c.text(
            px - Canvas::text_width(&s, 1) / 2,
            y + 6,
            &s,
            1,
            [80, 80, 80],
        );
        t += step;
    }
    c.text(
        x + w / 2 - Canvas::text_width(label, 1) / 2,
        y + 18,
        label,
        1,
        [0, 0, 0],
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colormap_ends_and_text_pixels() {
        assert_eq!(colormap(0.0), [68, 1, 84]);
        assert_eq!(colormap(1.0), [253, 231, 37]);
        let mut c = Canvas::new(20, 10);
        c.text(0, 0, "1", 1, [0, 0, 0]);
        // '1' has 10 set pixels.
        let dark = c.data.chunks(3).filter(|p| p[0] == 0).count();
        assert_eq!(dark, 10);
    }

    #[test]
    fn fig3_draws_heatmap_cells_in_the_colormap() {
        let layers = vec!["a".to_owned(), "b".to_owned()];
        let d = vec![vec![f64::NAN, 0.0, 1.0], vec![f64::NAN, 1.0, 0.0]];
        let c = fig3(&Fig3 {
            title: "t",
            axis: "query",
            layers: &layers,
            d: &d,
            events: &[EventMark {
                t: 1.0,
                kind: "grasp".into(),
            }],
        });
        let at = |x: usize, y: usize| {
            let i = (y * c.w + x) * 3;
            [c.data[i], c.data[i + 1], c.data[i + 2]]
        };
        // Row a (y 60..295), column 2 (x ~443..600): the maximum colour; column 0 undefined grey.
        assert_eq!(at(520, 150), colormap(1.0));
        assert_eq!(at(200, 150), [225, 225, 225]);
        assert_eq!(at(520, 400), colormap(0.0));
    }
}
