//! Correlated colour temperature: linear sRGB ↔ kelvin and a green–magenta tint.
//!
//! The terms gaffers and UsdLux use. A light's colour is a **linear sRGB** triple (Rec. 709
//! primaries, D65 white); its chromaticity goes through CIE XYZ to the CIE 1960 (u, v)
//! diagram, where the **correlated colour temperature** (CCT, kelvin) is the temperature of
//! the nearest point on the Planckian locus and the **tint** is the signed distance from the
//! locus, `Duv` (ANSI C78.377): positive above the locus (towards green), negative below
//! (towards magenta). Lightroom's and some camera "tint" sliders run the other way round.
//!
//! The Planckian locus is Krystek's rational approximation (Krystek 1985, "An algorithm to
//! calculate correlated colour temperature", Color Res. Appl. 10), accurate to about 1e-5 in
//! (u, v) from 1,000 to 15,000 K; the XYZ ↔ linear sRGB matrices are those of IEC 61966-2-1
//! (D65). The CCT is found by a golden-section search over mired (10⁶ / K), where the locus
//! is smooth, between [`MIN_KELVIN`] and [`MAX_KELVIN`].

/// Lowest temperature reported (a candle is about 1,850 K).
pub const MIN_KELVIN: f64 = 1000.0;
/// Highest temperature reported (a clear blue sky is 10,000 K and more).
pub const MAX_KELVIN: f64 = 15000.0;

/// Linear sRGB → CIE XYZ (D65), IEC 61966-2-1.
const RGB_TO_XYZ: [[f64; 3]; 3] = [
    [0.412_456_4, 0.357_576_1, 0.180_437_5],
    [0.212_672_9, 0.715_152_2, 0.072_175_0],
    [0.019_333_9, 0.119_192_0, 0.950_304_1],
];
/// CIE XYZ (D65) → linear sRGB, the inverse of [`RGB_TO_XYZ`].
const XYZ_TO_RGB: [[f64; 3]; 3] = [
    [3.240_454_2, -1.537_138_5, -0.498_531_4],
    [-0.969_266_0, 1.876_010_8, 0.041_556_0],
    [0.055_643_4, -0.204_025_9, 1.057_225_2],
];

fn mul(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// The Planckian locus at `kelvin` in CIE 1960 (u, v) (Krystek 1985).
pub fn planck_uv(kelvin: f64) -> (f64, f64) {
    let t = kelvin;
    let u = (0.860_117_757 + 1.541_182_54e-4 * t + 1.286_412_12e-7 * t * t)
        / (1.0 + 8.424_202_35e-4 * t + 7.081_451_63e-7 * t * t);
    let v = (0.317_398_726 + 4.228_062_45e-5 * t + 4.204_816_91e-8 * t * t)
        / (1.0 - 2.897_418_16e-5 * t + 1.614_560_53e-7 * t * t);
    (u, v)
}

/// The unit normal of the locus at `kelvin`, pointing to its green side (+v).
fn locus_normal(kelvin: f64) -> (f64, f64) {
    let h = kelvin * 1e-4;
    let (u0, v0) = planck_uv(kelvin - h);
    let (u1, v1) = planck_uv(kelvin + h);
    let (tu, tv) = (u1 - u0, v1 - v0);
    let len = (tu * tu + tv * tv).sqrt().max(1e-300);
    // Perpendicular to the tangent; of the two, the one with a positive v component.
    let (nu, nv) = (-tv / len, tu / len);
    if nv >= 0.0 {
        (nu, nv)
    } else {
        (-nu, -nv)
    }
}

/// CIE 1931 (x, y) of a linear sRGB colour; `None` for black or a colour outside the
/// positive cone.
pub fn rgb_to_xy(rgb: [f64; 3]) -> Option<(f64, f64)> {
    if rgb.iter().any(|c| !c.is_finite() || *c < 0.0) {
        return None;
    }
    let [x, y, z] = mul(&RGB_TO_XYZ, rgb);
    let s = x + y + z;
    (s > 1e-12).then(|| (x / s, y / s))
}

fn xy_to_uv(x: f64, y: f64) -> (f64, f64) {
    let d = -2.0 * x + 12.0 * y + 3.0;
    (4.0 * x / d, 6.0 * y / d)
}

fn uv_to_xy(u: f64, v: f64) -> (f64, f64) {
    let d = 2.0 * u - 8.0 * v + 4.0;
    (3.0 * u / d, 2.0 * v / d)
}

/// The correlated colour temperature (kelvin, clamped to [[`MIN_KELVIN`], [`MAX_KELVIN`]])
/// and Duv of a chromaticity (x, y).
pub fn xy_to_cct(x: f64, y: f64) -> (f64, f64) {
    let (u, v) = xy_to_uv(x, y);
    let dist2 = |mired: f64| {
        let (pu, pv) = planck_uv(1e6 / mired);
        (pu - u).powi(2) + (pv - v).powi(2)
    };
    // Golden-section search over mired, where the distance is unimodal near the locus.
    let (mut a, mut b) = (1e6 / MAX_KELVIN, 1e6 / MIN_KELVIN);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (dist2(c), dist2(d));
    for _ in 0..80 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = dist2(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = dist2(d);
        }
    }
    let kelvin = 1e6 / ((a + b) / 2.0);
    let (pu, pv) = planck_uv(kelvin);
    let (nu, nv) = locus_normal(kelvin);
    let duv = (u - pu) * nu + (v - pv) * nv;
    (kelvin, duv)
}

/// Kelvin and Duv of a linear sRGB colour; `None` for black or negative colours.
pub fn rgb_to_cct(rgb: [f64; 3]) -> Option<(f64, f64)> {
    rgb_to_xy(rgb).map(|(x, y)| xy_to_cct(x, y))
}

/// The linear sRGB colour of a light at `kelvin` with tint `duv`, scaled so that its largest
/// channel is 1. Channels that fall outside sRGB's gamut (below about 1,900 K blue is
/// negative) are clipped to 0.
pub fn cct_to_rgb(kelvin: f64, duv: f64) -> [f64; 3] {
    let kelvin = kelvin.clamp(MIN_KELVIN, MAX_KELVIN);
    let (pu, pv) = planck_uv(kelvin);
    let (nu, nv) = locus_normal(kelvin);
    let (x, y) = uv_to_xy(pu + duv * nu, pv + duv * nv);
    let xyz = [x / y, 1.0, (1.0 - x - y) / y];
    let rgb = mul(&XYZ_TO_RGB, xyz).map(|c| c.max(0.0));
    let m = rgb.iter().cloned().fold(0.0, f64::max).max(1e-12);
    rgb.map(|c| c / m)
}

/// The angle in degrees between two RGB colours seen as vectors (the "recovery angle" of
/// colour-constancy papers): 0 for the same chromaticity at any brightness.
pub fn recovery_angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let nb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    if na < 1e-300 || nb < 1e-300 {
        return 90.0;
    }
    (dot / (na * nb)).clamp(-1.0, 1.0).acos().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn illuminant_a_and_d65_have_their_published_temperatures() {
        // CIE illuminant A: 2856 K on the locus, xy (0.44757, 0.40745).
        let (t, duv) = xy_to_cct(0.44757, 0.40745);
        assert!((t - 2856.0).abs() < 3.0, "{t}");
        assert!(duv.abs() < 3e-4, "{duv}");
        // D65: 6504 K, about 0.0032 above the locus (greenish of it).
        let (t, duv) = xy_to_cct(0.31271, 0.32902);
        assert!((t - 6504.0).abs() < 6.0, "{t}");
        assert!((duv - 0.0032).abs() < 3e-4, "{duv}");
        // sRGB white is D65.
        let (t, _) = rgb_to_cct([1.0, 1.0, 1.0]).unwrap();
        assert!((t - 6504.0).abs() < 6.0, "{t}");
    }

    #[test]
    fn warm_is_low_and_cool_is_high_and_the_round_trip_holds() {
        let warm = cct_to_rgb(2700.0, 0.0);
        let cool = cct_to_rgb(8000.0, 0.0);
        assert!(warm[0] > warm[1] && warm[1] > warm[2], "{warm:?}");
        assert!(cool[2] > cool[0], "{cool:?}");
        for k in [2700.0, 3200.0, 4300.0, 5600.0, 6500.0, 8000.0, 12000.0] {
            for duv in [-0.01, 0.0, 0.006] {
                let rgb = cct_to_rgb(k, duv);
                let (t, d) = rgb_to_cct(rgb).unwrap();
                assert!((t - k).abs() / k < 2e-3, "{k} {duv}: {t}");
                assert!((d - duv).abs() < 2e-4, "{k} {duv}: {d}");
            }
        }
    }

    #[test]
    fn a_candle_clips_blue_but_stays_warm() {
        // Below about 1,900 K blue is outside sRGB: clipped to 0, the colour stays orange.
        let c = cct_to_rgb(1800.0, 0.0);
        assert_eq!(c[0], 1.0);
        assert!(c[2] < 0.05 && c[1] > 0.1 && c[1] < 0.4, "{c:?}");
        let (t, _) = rgb_to_cct(c).unwrap();
        assert!((t - 1800.0).abs() < 150.0, "{t}");
    }

    #[test]
    fn tint_is_positive_towards_green() {
        let (_, green) = rgb_to_cct([0.9, 1.0, 0.9]).unwrap();
        let (_, magenta) = rgb_to_cct([1.0, 0.9, 1.0]).unwrap();
        assert!(green > 0.0 && magenta < 0.0, "{green} {magenta}");
    }

    #[test]
    fn recovery_angle_ignores_brightness() {
        assert!(recovery_angle([1.0, 0.5, 0.2], [2.0, 1.0, 0.4]) < 1e-6);
        let a = recovery_angle([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!((a - 90.0).abs() < 1e-9);
        assert!(rgb_to_cct([0.0, 0.0, 0.0]).is_none());
        assert!(rgb_to_cct([-1.0, 0.5, 0.5]).is_none());
    }
}
