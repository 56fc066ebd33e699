//! The map as a picture for people (terrain §4, `image/png`): the `any` layer coloured
//! green (cheapest) → yellow → red (dearest feasible), black lethal, grey unknown, north up,
//! with a legend strip below: the colour bar with its cost range and the two swatches.
//!
//! The legend's few words and numbers are drawn with a 5 × 7 pixel font of the characters it
//! uses (hand-written below: a font rasteriser crate would need a font file to embed for the
//! sake of a dozen glyphs). PNG encoding is the `png` crate's.

use super::nav2::Cell;

const LETHAL: [u8; 3] = [0, 0, 0];
const UNKNOWN: [u8; 3] = [150, 150, 150];
const BACKGROUND: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [20, 20, 20];

/// Green → yellow → red at `t` in [0, 1].
pub fn ramp(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    if t < 0.5 {
        [(510.0 * t) as u8, 170, 0]
    } else {
        [220, (170.0 * (2.0 - 2.0 * t)) as u8, 0]
    }
}

/// 5 × 7 glyphs, one row per byte (bit 4 leftmost).
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        'e' => [0, 0, 0x0E, 0x11, 0x1F, 0x10, 0x0E],
        'a' => [0, 0, 0x0E, 0x01, 0x0F, 0x11, 0x0F],
        'c' => [0, 0, 0x0E, 0x10, 0x10, 0x11, 0x0E],
        'f' => [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08],
        'g' => [0, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'h' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11],
        'i' => [0x04, 0, 0x0C, 0x04, 0x04, 0x04, 0x0E],
        'j' => [0x02, 0, 0x06, 0x02, 0x02, 0x12, 0x0C],
        'k' => [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12],
        'l' => [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'm' => [0, 0, 0x1A, 0x15, 0x15, 0x11, 0x11],
        'n' => [0, 0, 0x16, 0x19, 0x11, 0x11, 0x11],
        'o' => [0, 0, 0x0E, 0x11, 0x11, 0x11, 0x0E],
        'p' => [0, 0, 0x1E, 0x11, 0x1E, 0x10, 0x10],
        'r' => [0, 0, 0x16, 0x19, 0x10, 0x10, 0x10],
        's' => [0, 0, 0x0E, 0x10, 0x0E, 0x01, 0x1E],
        't' => [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06],
        'u' => [0, 0, 0x11, 0x11, 0x11, 0x13, 0x0D],
        'w' => [0, 0, 0x11, 0x11, 0x15, 0x15, 0x0A],
        'y' => [0, 0, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        '_' => [0, 0, 0, 0, 0, 0, 0x1F],
        '/' => [0, 0x01, 0x02, 0x04, 0x08, 0x10, 0],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        _ => [0; 7],
    }
}

struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn new(width: usize, height: usize) -> Canvas {
        let mut rgb = Vec::with_capacity(width * height * 3);
        for _ in 0..width * height {
            rgb.extend_from_slice(&BACKGROUND);
        }
        Canvas { width, height, rgb }
    }

    fn put(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let k = 3 * (y * self.width + x);
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }

    fn rect(&mut self, x: usize, y: usize, w: usize, h: usize, c: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.put(xx, yy, c);
            }
        }
    }

    /// Text at `(x, y)` (top left), `scale` pixels per font pixel; returns the width drawn.
    fn text(&mut self, x: usize, y: usize, s: &str, scale: usize) -> usize {
        let mut cx = x;
        for ch in s.chars() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        self.rect(cx + col * scale, y + row * scale, scale, scale, INK);
                    }
                }
            }
            cx += 6 * scale;
        }
        cx - x
    }
}

/// Formats a cost for the legend with the decimals that give `scale` 3 significant digits.
fn label(x: f64, scale: f64) -> String {
    let digits = if scale > 0.0 {
        (2 - scale.abs().log10().floor() as i32).clamp(0, 6) as usize
    } else {
        0
    };
    format!("{x:.digits$}")
}

/// The PNG of `cells` (`rows × cols`, north row first), costs coloured over `range`, with the
/// legend naming `cost_name`.
pub fn png(
    rows: usize,
    cols: usize,
    cells: &[Cell],
    range: Option<(f64, f64)>,
    cost_name: &str,
) -> Result<Vec<u8>, String> {
    // Small maps are enlarged to about 600 pixels across; large ones keep a pixel per cell.
    let k = (600 / cols.max(rows).max(1)).clamp(1, 32);
    let (w_map, h_map) = (cols * k, rows * k);
    let width = w_map.max(420);
    let legend = 56;
    let mut c = Canvas::new(width, h_map + legend);
    let (lo, hi) = range.unwrap_or((0.0, 0.0));
    let span = hi - lo;
    for r in 0..rows {
        for col in 0..cols {
            let colour = match cells[r * cols + col] {
                Cell::Cost(x) if span > 0.0 => ramp((x - lo) / span),
                Cell::Cost(_) => ramp(0.0),
                Cell::Lethal => LETHAL,
                Cell::Unknown => UNKNOWN,
            };
            c.rect(col * k, r * k, k, k, colour);
        }
    }
    // Legend: the colour bar from lo to hi, then the two swatches.
    let y = h_map + 8;
    let bar = 160;
    for x in 0..bar {
        let t = x as f64 / (bar - 1) as f64;
        c.rect(8 + x, y, 1, 14, ramp(t));
    }
    c.text(8, y + 20, &label(lo, hi), 2);
    let hi_text = label(hi, hi);
    c.text(8 + bar - 12 * hi_text.len(), y + 20, &hi_text, 2);
    let mut x = 8 + bar + 16;
    c.rect(x, y, 14, 14, LETHAL);
    x += 20;
    x += c.text(x, y + 1, "lethal", 2) + 14;
    c.rect(x, y, 14, 14, UNKNOWN);
    x += 20;
    c.text(x, y + 1, "unknown", 2);
    c.text(8 + bar + 16, y + 22, &cost_name.replace('_', " "), 1);
    encode(&c)
}

fn encode(c: &Canvas) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, c.width as u32, c.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&c.rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The PNG decodes (with the same crate's reader) to the size and the colours drawn.
    #[test]
    fn the_picture_has_the_map_and_a_legend() {
        let cells = [
            Cell::Cost(0.0),
            Cell::Cost(1.0),
            Cell::Lethal,
            Cell::Unknown,
            Cell::Cost(0.5),
            Cell::Cost(0.25),
        ];
        let bytes = png(2, 3, &cells, Some((0.0, 1.0)), "traction_effort").unwrap();
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        let k = 200; // 600 / 3 columns, clamped to 32
        let k = k.min(32);
        assert_eq!(info.width as usize, (3 * k).max(420));
        assert_eq!(info.height as usize, 2 * k + 56);
        let px = |x: usize, y: usize| {
            let o = 3 * (y * info.width as usize + x);
            [buf[o], buf[o + 1], buf[o + 2]]
        };
        assert_eq!(px(k / 2, k / 2), ramp(0.0));
        assert_eq!(px(k + k / 2, k / 2), ramp(1.0));
        assert_eq!(px(2 * k + k / 2, k / 2), LETHAL);
        assert_eq!(px(k / 2, k + k / 2), UNKNOWN);
        assert_eq!(ramp(0.0), [0, 170, 0]);
        assert_eq!(ramp(1.0), [220, 0, 0]);
        // The legend has ink in it.
        let ink = (2 * k..2 * k + 56)
            .flat_map(|y| (0..info.width as usize).map(move |x| (x, y)))
            .filter(|(x, y)| px(*x, *y) == INK)
            .count();
        assert!(ink > 100, "{ink}");
    }
}
