//! The pictures' colours, and the 256-colour GIF palette that holds the
//! blends anti-aliasing paints along their edges.
//!
//! Shapes are drawn in the sixteen named colours of [`PALETTE`]; the
//! rasteriser blends them where a shape covers part of a pixel. A GIF frame
//! is paletted, so [`Quantizer`] maps every pixel to the nearest of 256
//! colours: the named ones first (an exact colour keeps its index, and a
//! picture without edges encodes without loss), then a 6 × 6 × 6 colour cube
//! and a ramp of greys for the blends. The palette is fixed, so encoding
//! needs no per-frame colour search beyond the few blends a frame adds.

use std::collections::HashMap;

/// The named colours of every picture; a drawing call takes an index into it.
pub const PALETTE: [[u8; 3]; 16] = [
    [255, 255, 255], // 0 background
    [0, 0, 0],       // 1 black
    [90, 90, 90],    // 2 dark grey
    [200, 200, 200], // 3 light grey
    [202, 152, 101], // 4 pole
    [129, 132, 203], // 5 axle
    [204, 77, 77],   // 6 red
    [40, 160, 60],   // 7 green
    [40, 90, 200],   // 8 blue
    [230, 200, 40],  // 9 yellow
    [0, 204, 204],   // 10 cyan
    [204, 204, 0],   // 11 olive
    [235, 235, 245], // 12 pale
    [120, 80, 40],   // 13 brown
    [160, 220, 160], // 14 pale green
    [245, 245, 245], // 15 near white
];

/// Palette index of the background.
pub const BACKGROUND: u8 = 0;
pub(crate) const BLACK: u8 = 1;
pub(crate) const DARK: u8 = 2;
pub(crate) const LIGHT: u8 = 3;
pub(crate) const POLE: u8 = 4;
pub(crate) const AXLE: u8 = 5;
pub(crate) const RED: u8 = 6;
pub(crate) const GREEN: u8 = 7;
pub(crate) const BLUE: u8 = 8;
pub(crate) const YELLOW: u8 = 9;
pub(crate) const CYAN: u8 = 10;
pub(crate) const OLIVE: u8 = 11;
pub(crate) const PALE: u8 = 12;
pub(crate) const PALE_GREEN: u8 = 14;

/// The RGB of a named colour (an index past the palette reads as black).
pub fn rgb(color: u8) -> [u8; 3] {
    PALETTE
        .get(usize::from(color))
        .copied()
        .unwrap_or([0, 0, 0])
}

/// Levels of each channel in the blend cube.
const CUBE_LEVELS: usize = 6;
/// Greys between the cube's grey levels.
const GREYS: usize = 256 - PALETTE.len() - CUBE_LEVELS * CUBE_LEVELS * CUBE_LEVELS;

/// The 256 colours of every GIF frame: [`PALETTE`], the colour cube, the greys.
pub fn gif_palette() -> [[u8; 3]; 256] {
    let mut colors = [[0u8; 3]; 256];
    colors[..PALETTE.len()].copy_from_slice(&PALETTE);
    let level = |i: usize| (i * 255 / (CUBE_LEVELS - 1)) as u8;
    let cube = (0..CUBE_LEVELS * CUBE_LEVELS * CUBE_LEVELS).map(|i| {
        [
            level(i / (CUBE_LEVELS * CUBE_LEVELS)),
            level(i / CUBE_LEVELS % CUBE_LEVELS),
            level(i % CUBE_LEVELS),
        ]
    });
    let greys = (1..=GREYS).map(|i| {
        let v = (i * 255 / (GREYS + 1)) as u8;
        [v, v, v]
    });
    for (slot, color) in colors[PALETTE.len()..].iter_mut().zip(cube.chain(greys)) {
        *slot = color;
    }
    colors
}

/// Maps RGB pixels to the nearest colour of [`gif_palette`] (squared
/// distance; ties to the lower index, so a named colour wins), remembering
/// each colour it has seen.
#[derive(Debug, Clone)]
pub struct Quantizer {
    palette: [[u8; 3]; 256],
    seen: HashMap<[u8; 3], u8>,
}

impl Default for Quantizer {
    fn default() -> Self {
        Quantizer::new()
    }
}

impl Quantizer {
    /// A quantizer over [`gif_palette`], with the named colours known.
    pub fn new() -> Quantizer {
        let seen = PALETTE
            .iter()
            .enumerate()
            .map(|(i, &c)| (c, i as u8))
            .collect();
        Quantizer {
            palette: gif_palette(),
            seen,
        }
    }

    /// The palette index nearest to `color`.
    pub fn index(&mut self, color: [u8; 3]) -> u8 {
        if let Some(&i) = self.seen.get(&color) {
            return i;
        }
        let distance = |p: &[u8; 3]| -> u32 {
            (0..3)
                .map(|k| (i32::from(p[k]) - i32::from(color[k])).pow(2) as u32)
                .sum()
        };
        let nearest = (0..self.palette.len())
            .min_by_key(|&i| (distance(&self.palette[i]), i))
            .unwrap_or(0) as u8;
        self.seen.insert(color, nearest);
        nearest
    }

    /// Writes the palette index of every pixel of `rgba` (4 bytes a pixel,
    /// alpha ignored) into `out`, replacing what it held.
    pub fn quantize(&mut self, rgba: &[u8], out: &mut Vec<u8>) {
        out.clear();
        out.reserve(rgba.len() / 4);
        // Runs of one colour are long: look a colour up once per run.
        let mut last: Option<([u8; 3], u8)> = None;
        for pixel in rgba.chunks_exact(4) {
            let color = [pixel[0], pixel[1], pixel[2]];
            let index = match last {
                Some((c, i)) if c == color => i,
                _ => self.index(color),
            };
            last = Some((color, index));
            out.push(index);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_colours_keep_their_index_and_blends_land_near() {
        let palette = gif_palette();
        assert_eq!(&palette[..PALETTE.len()], &PALETTE[..]);
        let mut q = Quantizer::new();
        for (i, &c) in PALETTE.iter().enumerate() {
            assert_eq!(q.index(c), i as u8);
        }
        // Every colour is within half a cube step of some palette colour.
        for color in [[17, 200, 93], [128, 128, 128], [250, 3, 77], [64, 70, 180]] {
            let nearest = palette[usize::from(q.index(color))];
            for k in 0..3 {
                let gap = (i32::from(nearest[k]) - i32::from(color[k])).abs();
                assert!(gap <= 26, "{color:?} → {nearest:?}");
            }
        }
        // A grey half-way between cube levels finds a grey of the ramp.
        let grey = palette[usize::from(q.index([25, 25, 25]))];
        assert!(
            grey[0] == grey[1] && (grey[0] as i32 - 25).abs() <= 6,
            "{grey:?}"
        );
    }

    #[test]
    fn quantize_maps_every_pixel() {
        let mut q = Quantizer::new();
        let rgba = [
            255, 255, 255, 255, 255, 255, 255, 255, 0, 0, 0, 255, 40, 90, 200, 255,
        ];
        let mut out = vec![9; 7];
        q.quantize(&rgba, &mut out);
        assert_eq!(out, [BACKGROUND, BACKGROUND, BLACK, BLUE]);
    }
}
