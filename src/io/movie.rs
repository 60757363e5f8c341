//! Movie and image encoding of rendered frames: PNG bytes, and GIF frames
//! with a palette of the image's own most frequent colours.
//!
//! A tissue picture has few colours (one flat fill per cell, the edges, the
//! legend) plus anti-aliased text, so its 256 most frequent colours cover
//! nearly every pixel exactly and the rest (text edges) take the nearest of
//! them. This is several times faster than a general quantiser (the `gif`
//! crate's NeuQuant took about 100 ms for a 800 x 700 frame here) and keeps
//! the fills exact.

use anyhow::Result;
use std::collections::HashMap;

/// An RGB image (row-major, 3 bytes per pixel) as PNG bytes.
pub fn png_bytes((w, h): (u32, u32), rgb: &[u8]) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgb)?;
    }
    Ok(bytes)
}

/// A GIF frame of an RGB image with its own palette (see the module doc);
/// `delay` in hundredths of a second.
pub fn gif_frame((w, h): (u16, u16), rgb: &[u8], delay: u16) -> gif::Frame<'static> {
    // Runs of one colour (most of a row inside a cell) cost one look-up.
    let runs = runs(rgb);
    let mut counts: HashMap<[u8; 3], u32> = HashMap::new();
    for &(c, n) in &runs {
        *counts.entry(c).or_insert(0) += n;
    }
    let mut by_count: Vec<([u8; 3], u32)> = counts.into_iter().collect();
    // Most frequent first; ties by colour so the palette is deterministic.
    by_count.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let palette: Vec<[u8; 3]> = by_count.iter().take(256).map(|c| c.0).collect();
    let mut index: HashMap<[u8; 3], u8> = palette
        .iter()
        .enumerate()
        .map(|(i, &c)| (c, i as u8))
        .collect();
    let nearest = |c: [u8; 3]| {
        let d = |p: &[u8; 3]| {
            (0..3)
                .map(|k| (p[k] as i32 - c[k] as i32).pow(2))
                .sum::<i32>()
        };
        (0..palette.len())
            .min_by_key(|&i| d(&palette[i]))
            .unwrap_or(0) as u8
    };
    let mut buffer = Vec::with_capacity(rgb.len() / 3);
    for (c, n) in runs {
        let i = *index.entry(c).or_insert_with(|| nearest(c));
        buffer.extend(std::iter::repeat_n(i, n as usize));
    }
    gif::Frame {
        width: w,
        height: h,
        delay,
        palette: Some(palette.concat()),
        buffer: buffer.into(),
        ..gif::Frame::default()
    }
}

/// The image as runs of equal pixels `(colour, length)`.
fn runs(rgb: &[u8]) -> Vec<([u8; 3], u32)> {
    let mut runs: Vec<([u8; 3], u32)> = Vec::new();
    for p in rgb.chunks_exact(3) {
        let c = [p[0], p[1], p[2]];
        match runs.last_mut() {
            Some((last, n)) if *last == c => *n += 1,
            _ => runs.push((c, 1)),
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn few_colours_stay_exact_and_many_take_the_nearest() {
        // 300 distinct colours, the first 256 more frequent than the rest.
        let mut rgb = Vec::new();
        for i in 0..300u32 {
            let repeat = if i < 256 { 3 } else { 1 };
            for _ in 0..repeat {
                rgb.extend([(i % 256) as u8, (i / 256) as u8 * 100, 7]);
            }
        }
        let n = rgb.len() / 3;
        let frame = gif_frame((n as u16, 1), &rgb, 5);
        let palette = frame.palette.as_ref().unwrap();
        assert_eq!(palette.len(), 3 * 256);
        for (p, &i) in rgb.chunks_exact(3).zip(frame.buffer.iter()) {
            let q = &palette[3 * i as usize..3 * i as usize + 3];
            if p[1] == 0 {
                assert_eq!(p, q, "a frequent colour is exact");
            } else {
                // (k, 100, 7), not in the palette: its nearest entry is
                // (k, 0, 7), every other one is further in red as well.
                assert_eq!(q, [p[0], 0, 7]);
            }
        }
    }
}
