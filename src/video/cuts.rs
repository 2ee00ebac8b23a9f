//! Hard-cut detection between consecutive decoded frames.
//!
//! ## The measure
//! Each decoded frame is reduced to a [`Signature`]: the mean 8-bit luma of a
//! [`GRID_W`] x [`GRID_H`] grid of blocks (read straight from the Y plane for YUV frames,
//! from an FFmpeg grey conversion otherwise). The difference of two frames is
//!
//! `D = mean over blocks |m_a - m_b| / 255`, in [0, 1].
//!
//! A block grid, unlike a global histogram, sees a cut between two shots with the same tonal
//! distribution; unlike a per-pixel difference, it is barely moved by noise, grain and small
//! motion. A fade changes every block by the same small amount per frame (a one-second fade
//! from white to black at 25 fps gives D = 0.04 per frame).
//!
//! ## The adaptive threshold
//! A frame starts a new shot when `D > cut_threshold` **and** `D > RATIO x` the mean of the
//! last [`HISTORY`] differences since the previous cut (when there are any). The absolute
//! part ignores fades and lighting changes; the relative part ignores sustained fast motion
//! (pans, shaky camera), where every difference is large. After a cut the history restarts and
//! no cut is declared for [`MIN_SHOT_FRAMES`] frames.

/// Blocks across and down.
pub(crate) const GRID_W: usize = 16;
pub(crate) const GRID_H: usize = 9;
/// Default absolute threshold of the block-luma difference.
pub const DEFAULT_CUT_THRESHOLD: f64 = 0.1;
/// A cut's difference must also exceed this multiple of the recent mean difference.
pub(crate) const RATIO: f64 = 3.0;
/// Number of previous differences averaged for the relative test.
pub(crate) const HISTORY: usize = 8;
/// Frames after a cut during which no new cut is declared (the shortest shot, in frames);
/// they refill the history of the new shot.
pub(crate) const MIN_SHOT_FRAMES: usize = 4;

/// Columns and rows of the luma subsample a [`Signature`] reads (at most about; every row
/// it samples is read whole from memory, so rows are what the cost depends on).
pub(crate) const SAMPLE_COLUMNS: usize = 256;
pub(crate) const SAMPLE_ROWS: usize = 72;

/// Mean luma of each block, row-major, [0, 255].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Signature(pub [f32; GRID_W * GRID_H]);

impl Signature {
    /// Computes the signature of an 8-bit luma plane of `width` x `height` pixels whose rows
    /// are `stride` bytes apart. Reads a regular subsample of at most about
    /// [`SAMPLE_COLUMNS`] x [`SAMPLE_ROWS`] pixels (every `width / 256`-th pixel of every
    /// `height / 72`-th row; 128 samples per block), so that the cost does not grow with the
    /// resolution. Returns `None` when the plane is
    /// smaller than the grid or shorter than its size says.
    pub(crate) fn from_luma(
        plane: &[u8],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Option<Self> {
        if width < GRID_W || height < GRID_H || stride < width {
            return None;
        }
        let needed = (height - 1).checked_mul(stride)?.checked_add(width)?;
        if plane.len() < needed {
            return None;
        }
        let step_x = (width / SAMPLE_COLUMNS).max(1);
        let step_y = (height / SAMPLE_ROWS).max(1);
        // Block bx holds the columns x with x * GRID_W / width == bx: a contiguous range,
        // summed as integers (exact) without a division per pixel.
        let column_start = |bx: usize| (bx * width).div_ceil(GRID_W);
        let mut sums = [0u64; GRID_W * GRID_H];
        let mut counts = [0u32; GRID_W * GRID_H];
        for y in (0..height).step_by(step_y) {
            let by = y * GRID_H / height;
            let row = &plane[y * stride..y * stride + width];
            for bx in 0..GRID_W {
                // The first sampled column (a multiple of step_x) at or after the start.
                let lo = column_start(bx).div_ceil(step_x) * step_x;
                let hi = column_start(bx + 1).min(width);
                if lo >= hi {
                    continue;
                }
                let i = by * GRID_W + bx;
                let samples = row[lo..hi].iter().step_by(step_x);
                counts[i] += samples.len() as u32;
                sums[i] += samples.map(|&v| u64::from(v)).sum::<u64>();
            }
        }
        let mut means = [0f32; GRID_W * GRID_H];
        for ((m, s), c) in means.iter_mut().zip(sums.iter()).zip(counts.iter()) {
            *m = if *c > 0 {
                (*s as f64 / f64::from(*c)) as f32
            } else {
                0.0
            };
        }
        Some(Signature(means))
    }

    /// The frame difference `D` in [0, 1].
    pub(crate) fn difference(&self, other: &Signature) -> f64 {
        let total: f64 = self
            .0
            .iter()
            .zip(other.0.iter())
            .map(|(a, b)| f64::from((a - b).abs()))
            .sum();
        total / (GRID_W * GRID_H) as f64 / 255.0
    }
}

/// Feeds on the signatures of consecutive frames and says where shots change.
#[derive(Debug, Clone)]
pub(crate) struct CutDetector {
    threshold: f64,
    previous: Option<Signature>,
    history: Vec<f64>,
    cooldown: usize,
}

impl CutDetector {
    pub(crate) fn new(threshold: f64) -> Self {
        CutDetector {
            threshold,
            previous: None,
            history: Vec::with_capacity(HISTORY),
            cooldown: 0,
        }
    }

    /// Takes the next frame's signature; returns `Some(D)` when this frame starts a new shot.
    pub(crate) fn push(&mut self, signature: Signature) -> Option<f64> {
        let previous = self.previous.replace(signature);
        let current = self.previous.as_ref()?;
        let d = previous?.difference(current);
        let recent = if self.history.is_empty() {
            0.0
        } else {
            self.history.iter().sum::<f64>() / self.history.len() as f64
        };
        if self.cooldown > 0 {
            self.cooldown -= 1;
        } else if d > self.threshold && d > RATIO * recent {
            self.history.clear();
            self.cooldown = MIN_SHOT_FRAMES;
            return Some(d);
        }
        if self.history.len() == HISTORY {
            self.history.remove(0);
        }
        self.history.push(d);
        None
    }

    /// Forgets the previous frame (after a seek, or a gap left by corrupt data).
    pub(crate) fn reset(&mut self) {
        self.previous = None;
        self.history.clear();
        self.cooldown = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: usize, h: usize, v: u8) -> Vec<u8> {
        vec![v; w * h]
    }

    fn half(w: usize, h: usize, left: u8, right: u8) -> Vec<u8> {
        let mut p = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                p[y * w + x] = if x < w / 2 { left } else { right };
            }
        }
        p
    }

    #[test]
    fn signature_respects_stride_and_block_layout() {
        // 32 x 18 plane with 8 bytes of padding per row holding garbage.
        let (w, h, stride) = (32, 18, 40);
        let mut plane = vec![255u8; stride * h];
        for y in 0..h {
            for x in 0..w {
                plane[y * stride + x] = if x < 16 { 10 } else { 200 };
            }
        }
        let s = Signature::from_luma(&plane, w, h, stride).expect("big enough");
        assert_eq!(s.0[0], 10.0);
        assert_eq!(s.0[GRID_W - 1], 200.0);
        assert_eq!(s.0[GRID_W * GRID_H - 1], 200.0);
        assert!(Signature::from_luma(&plane[..100], w, h, stride).is_none());
        assert!(Signature::from_luma(&plane, 8, 4, 8).is_none());
    }

    #[test]
    fn signature_is_the_block_mean_of_the_regular_subsample() {
        // Against the definition, pixel by pixel: every sampled pixel (x a multiple of
        // step_x, y of step_y) lands in block (x * GRID_W / width, y * GRID_H / height).
        let mut rng = crate::testing::Rng(0x2545_F491_4F6C_DD1D);
        for (w, h, stride) in [
            (1280, 720, 1344),
            (333, 97, 333),
            (1920, 1080, 1920),
            (17, 9, 20),
            (515, 290, 515),
        ] {
            let plane = rng.bytes(stride * h);
            let (step_x, step_y) = ((w / SAMPLE_COLUMNS).max(1), (h / SAMPLE_ROWS).max(1));
            let mut sums = [0f64; GRID_W * GRID_H];
            let mut counts = [0f64; GRID_W * GRID_H];
            for y in (0..h).step_by(step_y) {
                for x in (0..w).step_by(step_x) {
                    let i = (y * GRID_H / h) * GRID_W + x * GRID_W / w;
                    sums[i] += f64::from(plane[y * stride + x]);
                    counts[i] += 1.0;
                }
            }
            let s = Signature::from_luma(&plane, w, h, stride).expect("big enough");
            for i in 0..GRID_W * GRID_H {
                assert!(counts[i] > 0.0, "{w}x{h}: block {i} empty");
                assert_eq!(s.0[i], (sums[i] / counts[i]) as f32, "{w}x{h}: block {i}");
            }
        }
    }

    #[test]
    fn difference_is_the_mean_absolute_block_change() {
        let a = Signature::from_luma(&flat(64, 36, 0), 64, 36, 64).expect("ok");
        let b = Signature::from_luma(&flat(64, 36, 255), 64, 36, 64).expect("ok");
        let c = Signature::from_luma(&half(64, 36, 0, 255), 64, 36, 64).expect("ok");
        assert!((a.difference(&b) - 1.0).abs() < 1e-9);
        assert!((a.difference(&c) - 0.5).abs() < 1e-9);
        assert_eq!(c.difference(&c), 0.0);
    }

    #[test]
    fn a_swap_is_a_cut_and_a_fade_is_not() {
        let (w, h) = (64, 36);
        let mut det = CutDetector::new(DEFAULT_CUT_THRESHOLD);
        // 50-frame fade from 250 to 0: no cut.
        for i in 0..50 {
            let v = (250 - i * 5) as u8;
            let s = Signature::from_luma(&flat(w, h, v), w, h, w).expect("ok");
            assert_eq!(det.push(s), None, "fade frame {i}");
        }
        // A still shot (its first frame is a cut from black), then its mirror image, which
        // has the same histogram: a cut.
        let s = Signature::from_luma(&half(w, h, 0, 200), w, h, w).expect("ok");
        assert!(det.push(s.clone()).is_some());
        for _ in 0..MIN_SHOT_FRAMES + 2 {
            assert_eq!(det.push(s.clone()), None);
        }
        let s = Signature::from_luma(&half(w, h, 200, 0), w, h, w).expect("ok");
        assert!(det.push(s).is_some());
    }

    #[test]
    fn sustained_large_motion_is_not_a_cut_but_a_jump_above_it_is() {
        let (w, h) = (64, 36);
        let mut det = CutDetector::new(0.05);
        // Alternate between two frames 0.12 apart: every difference is large.
        let a = Signature::from_luma(&flat(w, h, 100), w, h, w).expect("ok");
        let b = Signature::from_luma(&flat(w, h, 130), w, h, w).expect("ok");
        assert_eq!(det.push(a.clone()), None);
        // The first large difference with no history is a cut.
        assert!(det.push(b.clone()).is_some());
        for i in 0..20 {
            let s = if i % 2 == 0 { a.clone() } else { b.clone() };
            assert_eq!(det.push(s), None, "frame {i}");
        }
        // A jump far above the alternation is a cut again.
        let c = Signature::from_luma(&flat(w, h, 255), w, h, w).expect("ok");
        assert!(det.push(c).is_some());
    }
}
