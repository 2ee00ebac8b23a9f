//! Runtime selection of the CPU's vector instructions for the analyser's hot loops.
//!
//! The build targets baseline x86-64 (SSE2), so it runs on any x86-64 machine. The per-pixel
//! loops of the analysis stages are written as plain loops over arrays that the compiler
//! vectorises; [`wide_fn!`](crate::wide_fn) compiles such a function a second time with AVX2
//! and FMA enabled and runs that copy when the processor has them (checked at run time, cached
//! by the standard library). Both copies perform the same operations in the same order — the
//! compiler neither fuses a multiply and an add into an FMA on its own nor reorders
//! floating-point sums — so they give the same results bit for bit; only the vector width
//! changes (tested in `tests` below and by every stage test, which runs the copy this machine
//! selects).

/// Whether the AVX2 copies run on this machine.
#[inline]
pub(crate) fn wide_vectors() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `fn name(args) -> ret { body }` compiled twice, for the baseline and for AVX2 +
/// FMA, calling the AVX2 copy when [`wide_vectors`] says so. `force_baseline` (tests only)
/// runs the baseline copy.
macro_rules! wide_fn {
    ($(#[$meta:meta])* $vis:vis fn $name:ident $(<$lt:lifetime>)? ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block) => {
        $(#[$meta])*
        $vis fn $name $(<$lt>)? ($($arg: $ty),*) -> $ret {
            #[inline(always)]
            fn body $(<$lt>)? ($($arg: $ty),*) -> $ret $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            unsafe fn wide $(<$lt>)? ($($arg: $ty),*) -> $ret {
                body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if $crate::common::simd::wide_vectors() && !$crate::common::simd::baseline_forced() {
                // SAFETY: the CPU features `wide` is compiled for were detected at run time.
                return unsafe { wide($($arg),*) };
            }
            body($($arg),*)
        }
    };
}

pub(crate) use wide_fn;

static FORCE_BASELINE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether the baseline copies were forced (see [`with_baseline`]).
#[inline]
pub(crate) fn baseline_forced() -> bool {
    FORCE_BASELINE.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(test)]
/// Runs `f` with the baseline copies on every thread (for comparing the two copies; as both
/// give the same results, other work running meanwhile is not affected beyond its speed).
pub(crate) fn with_baseline<R>(f: impl FnOnce() -> R) -> R {
    FORCE_BASELINE.store(true, std::sync::atomic::Ordering::Relaxed);
    let r = f();
    FORCE_BASELINE.store(false, std::sync::atomic::Ordering::Relaxed);
    r
}

#[cfg(test)]
mod tests {
    //! The AVX2 and baseline copies of every hot loop give identical results. (On a machine
    //! without AVX2 both runs take the baseline copy and the comparison is trivially true.)

    use crate::analysis::{blur, colour, direction, luminance, resample};

    fn noise(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 40) as f32 / (1u64 << 24) as f32
            })
            .collect()
    }

    #[test]
    fn wide_and_baseline_copies_agree_bit_for_bit() {
        let (w, h) = (203, 117);
        let rgb = noise(w * h * 3, 7);
        let y = noise(w * h, 11);
        let fg: Vec<bool> = noise(w * h, 13).iter().map(|&v| v > 0.2).collect();
        let opaque: Vec<bool> = noise(w * h, 17).iter().map(|&v| v > 0.1).collect();
        let decoded = crate::analysis::from_rgb8(&image::RgbImage::from_fn(611, 333, |x, y| {
            image::Rgb([
                (x * 7 % 256) as u8,
                (y * 3 % 256) as u8,
                ((x + y) % 256) as u8,
            ])
        }))
        .expect("decodes");
        let codes: Vec<u8> = noise(w * h * 3, 19)
            .iter()
            .map(|&v| (v * 255.0) as u8)
            .collect();
        let coded: Vec<f32> = codes
            .iter()
            .map(|&c| crate::common::colour::srgb8_to_linear(c))
            .collect();
        let run = || {
            (
                blur::blur_rgb(&rgb, Some(&opaque), w, h, 1.7),
                blur::gaussian_blur(&rgb, w, h, 3, 2.3),
                colour::analyse(&rgb, Some(&opaque)),
                direction::theta(&y, &fg, w, h),
                resample::to_working(&decoded, Some(100)).rgb,
                luminance::y_and_levels(&rgb),
                colour::analyse_with_codes(&coded, Some(&codes), None),
                (
                    luminance::y_plane_srgb8(&codes),
                    colour::analyse_codes(&codes, Some(&opaque)),
                    direction::beta_raw(&y, &fg, w, h, 133.3),
                ),
            )
        };
        let wide = run();
        let baseline = super::with_baseline(run);
        assert_eq!(wide.0, baseline.0);
        assert_eq!(wide.1, baseline.1);
        assert_eq!(wide.2, baseline.2);
        assert_eq!(wide.3, baseline.3);
        assert_eq!(wide.4, baseline.4);
        assert_eq!(wide.5, baseline.5);
        assert_eq!(wide.6, baseline.6);
        assert_eq!(wide.7, baseline.7);
    }

    #[cfg(feature = "video")]
    #[test]
    fn wide_and_baseline_yuv_reducers_agree_bit_for_bit() {
        use crate::video::yuv;
        // A 4:2:0 frame of noise (odd sizes: chroma rounds up), reduced by 4.2 and 3.9.
        let (fw, fh) = (941usize, 487usize);
        let (cw, ch) = (fw.div_ceil(2), fh.div_ceil(2));
        let bytes = |n: usize, seed: u64| -> Vec<u8> {
            noise(n, seed).iter().map(|&v| (v * 255.0) as u8).collect()
        };
        let (luma, cb, cr) = (bytes(fw * fh, 23), bytes(cw * ch, 29), bytes(cw * ch, 31));
        let frame = yuv::YuvImage {
            luma: yuv::Plane::packed(&luma, fw, fh, 1),
            chroma: yuv::Chroma::Planar {
                cb: yuv::Plane::packed(&cb, cw, ch, 1),
                cr: yuv::Plane::packed(&cr, cw, ch, 1),
            },
        };
        let matrix = yuv::YuvToRgb::new(yuv::Matrix::Bt709, false);
        let run = || yuv::Reducer::new((fw, fh), (cw, ch), (224, 125)).to_rgb(&frame, &matrix);
        let wide = run();
        assert!(wide.is_some());
        assert_eq!(wide, super::with_baseline(run));
    }
}
