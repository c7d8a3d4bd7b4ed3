//! Deterministic elementary functions (ports of FreeBSD/fdlibm e_exp, e_log, k_sin, k_cos, e_rem_pio2 medium
//! path, s_atan, e_atan2): pure IEEE arithmetic, no platform libm, so a seed writes the same bytes on every
//! machine. Errors < 1 ulp like fdlibm. `sqrt`, rounding and the basic operations are IEEE-exact already.
// The polynomial and splitting constants are quoted from fdlibm verbatim (more digits than an f64 holds).
#![allow(clippy::excessive_precision)]

use nalgebra::Complex;

type C64 = Complex<f64>;

fn hi_word(x: f64) -> i32 {
    (x.to_bits() >> 32) as i32
}

fn with_hi_word(x: f64, hi: i32) -> f64 {
    f64::from_bits(((hi as u32 as u64) << 32) | (x.to_bits() & 0xffff_ffff))
}

/// 2^k for −1022 ≤ k ≤ 1023.
fn pow2(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

pub fn exp(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const P1: f64 = 1.666_666_666_666_660_190_37e-01;
    const P2: f64 = -2.777_777_777_701_559_338_42e-03;
    const P3: f64 = 6.613_756_321_437_934_361_17e-05;
    const P4: f64 = -1.653_390_220_546_525_153_90e-06;
    const P5: f64 = 4.138_136_797_057_238_460_39e-08;
    if x.is_nan() {
        return x;
    }
    if x > 709.782_712_893_383_973 {
        return f64::INFINITY;
    }
    if x < -745.133_219_101_941_108 {
        return 0.0;
    }
    let ax = x.abs();
    let (hi, lo, k);
    if ax > 0.5 * std::f64::consts::LN_2 {
        k = if ax < 1.5 * std::f64::consts::LN_2 {
            if x > 0.0 { 1 } else { -1 }
        } else {
            (std::f64::consts::LOG2_E * x + if x > 0.0 { 0.5 } else { -0.5 }) as i32
        };
        let t = k as f64;
        hi = x - t * LN2_HI;
        lo = t * LN2_LO;
    } else if ax < 3.725_290_298_461_914e-9 {
        return 1.0 + x;
    } else {
        (hi, lo, k) = (x, 0.0, 0);
    }
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    if k == 0 {
        return 1.0 - ((r * c) / (c - 2.0) - r);
    }
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    if k >= -1021 { y * pow2(k) } else { y * pow2(k + 1000) * pow2(-1000) }
}

pub fn ln(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const LG: [f64; 7] = [
        6.666_666_666_666_735_130e-01,
        3.999_999_999_940_941_908e-01,
        2.857_142_874_366_239_149e-01,
        2.222_219_843_214_978_396e-01,
        1.818_357_216_161_805_012e-01,
        1.531_383_769_920_937_332e-01,
        1.479_819_860_511_658_591e-01,
    ];
    if x.is_nan() || x < 0.0 {
        return f64::NAN;
    }
    if x == 0.0 {
        return f64::NEG_INFINITY;
    }
    if x.is_infinite() {
        return x;
    }
    let mut x = x;
    let mut k = 0i32;
    let mut hx = hi_word(x);
    if hx < 0x0010_0000 {
        k -= 54;
        x *= 1.801_439_850_948_198_4e16;
        hx = hi_word(x);
    }
    k += (hx >> 20) - 1023;
    hx &= 0x000f_ffff;
    let i = (hx + 0x95f64) & 0x0010_0000;
    x = with_hi_word(x, hx | (i ^ 0x3ff0_0000));
    k += i >> 20;
    let f = x - 1.0;
    let dk = k as f64;
    if (0x000f_ffff & (2 + hx)) < 3 {
        if f == 0.0 {
            return dk * LN2_HI + dk * LN2_LO;
        }
        let r = f * f * (0.5 - 0.333_333_333_333_333_33 * f);
        return if k == 0 { f - r } else { dk * LN2_HI - ((r - dk * LN2_LO) - f) };
    }
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG[1] + w * (LG[3] + w * LG[5]));
    let t2 = z * (LG[0] + w * (LG[2] + w * (LG[4] + w * LG[6])));
    let r = t2 + t1;
    if ((hx - 0x6147a) | (0x6b851 - hx)) > 0 {
        let hfsq = 0.5 * f * f;
        if k == 0 { f - (hfsq - s * (hfsq + r)) } else { dk * LN2_HI - ((hfsq - (s * (hfsq + r) + dk * LN2_LO)) - f) }
    } else if k == 0 {
        f - s * (f - r)
    } else {
        dk * LN2_HI - ((s * (f - r) - dk * LN2_LO) - f)
    }
}

/// x^y for x > 0.
pub fn pow(x: f64, y: f64) -> f64 {
    exp(y * ln(x))
}

fn k_sin(x: f64, y: f64, iy: bool) -> f64 {
    const S1: f64 = -1.666_666_666_666_663_243_48e-01;
    const S2: f64 = 8.333_333_333_322_489_461_24e-03;
    const S3: f64 = -1.984_126_982_985_794_931_34e-04;
    const S4: f64 = 2.755_731_370_707_006_767_89e-06;
    const S5: f64 = -2.505_076_025_340_686_341_95e-08;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if !iy { x + v * (S1 + z * r) } else { x - ((z * (0.5 * y - v * r) - y) - v * S1) }
}

fn k_cos(x: f64, y: f64) -> f64 {
    const C1: f64 = 4.166_666_666_666_660_190_37e-02;
    const C2: f64 = -1.388_888_888_887_410_957_49e-03;
    const C3: f64 = 2.480_158_728_947_672_941_78e-05;
    const C4: f64 = -2.755_731_435_139_066_330_35e-07;
    const C5: f64 = 2.087_572_321_298_174_827_90e-09;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// x = n·π/2 + (y0 + y1), |y0 + y1| ≤ π/4 (Cody–Waite in three steps; exact enough for |x| < 1e8).
fn rem_pio2(x: f64) -> (i64, f64, f64) {
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
    const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
    const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
    const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
    const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
    const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
    let expo = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i32;
    let f_n = (x * std::f64::consts::FRAC_2_PI).round_ties_even();
    let mut r = x - f_n * PIO2_1;
    let mut w = f_n * PIO2_1T;
    let mut y0 = r - w;
    let ex = expo(x);
    if ex - expo(y0) > 16 {
        let t = r;
        w = f_n * PIO2_2;
        r = t - w;
        w = f_n * PIO2_2T - ((t - r) - w);
        y0 = r - w;
        if ex - expo(y0) > 49 {
            let t = r;
            w = f_n * PIO2_3;
            r = t - w;
            w = f_n * PIO2_3T - ((t - r) - w);
            y0 = r - w;
        }
    }
    (f_n as i64, y0, (r - y0) - w)
}

/// (sin x, cos x)
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= std::f64::consts::FRAC_PI_4 {
        return (k_sin(x, 0.0, false), k_cos(x, 0.0));
    }
    let (n, y0, y1) = rem_pio2(x);
    let (s, c) = (k_sin(y0, y1, true), k_cos(y0, y1));
    match n.rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

pub fn sin(x: f64) -> f64 {
    sin_cos(x).0
}

pub fn cos(x: f64) -> f64 {
    sin_cos(x).1
}

pub fn tan(x: f64) -> f64 {
    let (s, c) = sin_cos(x);
    s / c
}

pub fn tanh(x: f64) -> f64 {
    if x.abs() > 22.0 {
        return x.signum();
    }
    if x.abs() < 0.55 {
        // continued fraction x / (1 + x²/(3 + x²/(5 + …))), converged far below an ulp at this depth
        let x2 = x * x;
        let mut d = 31.0;
        for k in (0..15).rev() {
            d = (2 * k + 1) as f64 + x2 / d;
        }
        return x / d;
    }
    let e = exp(-2.0 * x.abs());
    x.signum() * (1.0 - e) / (1.0 + e)
}

pub fn atan(x: f64) -> f64 {
    const ATANHI: [f64; 4] = [
        4.636_476_090_008_060_935_15e-01,
        std::f64::consts::FRAC_PI_4,
        9.827_937_232_473_290_540_82e-01,
        std::f64::consts::FRAC_PI_2,
    ];
    const ATANLO: [f64; 4] = [
        2.269_877_745_296_168_709_24e-17,
        3.061_616_997_868_383_017_93e-17,
        1.390_331_103_123_099_845_16e-17,
        6.123_233_995_736_766_035_87e-17,
    ];
    const AT: [f64; 11] = [
        3.333_333_333_333_293_180_27e-01,
        -1.999_999_999_987_648_324_76e-01,
        1.428_571_427_250_346_637_11e-01,
        -1.111_111_040_546_235_578_80e-01,
        9.090_887_133_436_506_561_96e-02,
        -7.691_876_205_044_829_994_95e-02,
        6.661_073_137_387_531_206_69e-02,
        -5.833_570_133_790_573_486_45e-02,
        4.976_877_994_615_932_360_17e-02,
        -3.653_157_274_421_691_552_70e-02,
        1.628_582_011_536_578_236_23e-02,
    ];
    let ix = hi_word(x) & 0x7fff_ffff;
    if ix >= 0x4410_0000 {
        return if x > 0.0 { ATANHI[3] + ATANLO[3] } else { -ATANHI[3] - ATANLO[3] };
    }
    let (mut y, id): (f64, i32);
    if ix < 0x3fdc_0000 {
        if ix < 0x3e40_0000 {
            return x;
        }
        (y, id) = (x, -1);
    } else {
        let a = x.abs();
        (y, id) = if ix < 0x3ff3_0000 {
            if ix < 0x3fe6_0000 { ((2.0 * a - 1.0) / (2.0 + a), 0) } else { ((a - 1.0) / (a + 1.0), 1) }
        } else if ix < 0x4003_8000 {
            ((a - 1.5) / (1.0 + 1.5 * a), 2)
        } else {
            (-1.0 / a, 3)
        };
    }
    let z = y * y;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    if id < 0 {
        return y - y * (s1 + s2);
    }
    let i = id as usize;
    y = ATANHI[i] - ((y * (s1 + s2) - ATANLO[i]) - y);
    if x < 0.0 { -y } else { y }
}

/// atan2(y, x) for finite arguments.
pub fn atan2(y: f64, x: f64) -> f64 {
    const PI: f64 = std::f64::consts::PI;
    const PI_LO: f64 = 1.224_646_799_147_353_177_2e-16;
    if x == 1.0 {
        return atan(y);
    }
    let m = usize::from(y.is_sign_negative()) | (usize::from(x.is_sign_negative()) << 1);
    if y == 0.0 {
        return match m {
            0 | 1 => y,
            2 => PI,
            _ => -PI,
        };
    }
    if x == 0.0 {
        return if y > 0.0 { PI / 2.0 } else { -PI / 2.0 };
    }
    let expo = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i32;
    let k = expo(y) - expo(x);
    let z = if k > 60 {
        return if y > 0.0 { PI / 2.0 + 0.5 * PI_LO } else { -PI / 2.0 - 0.5 * PI_LO };
    } else if x < 0.0 && k < -60 {
        0.0
    } else {
        atan((y / x).abs())
    };
    match m {
        0 => z,
        1 => -z,
        2 => PI - (z - PI_LO),
        _ => (z - PI_LO) - PI,
    }
}

/// √(x² + y²) without overflow.
pub fn hypot(x: f64, y: f64) -> f64 {
    let (a, b) = (x.abs().max(y.abs()), x.abs().min(y.abs()));
    if a == 0.0 {
        return 0.0;
    }
    let r = b / a;
    a * (1.0 + r * r).sqrt()
}

/// x^n by repeated squaring (exact order of operations everywhere).
pub fn powi(x: f64, n: u32) -> f64 {
    let (mut base, mut e, mut acc) = (x, n, 1.0);
    while e > 0 {
        if e & 1 == 1 {
            acc *= base;
        }
        base *= base;
        e >>= 1;
    }
    acc
}

pub fn cexp(z: C64) -> C64 {
    let (s, c) = sin_cos(z.im);
    let e = exp(z.re);
    C64::new(e * c, e * s)
}

pub fn cabs(z: C64) -> f64 {
    hypot(z.re, z.im)
}

pub fn carg(z: C64) -> f64 {
    atan2(z.im, z.re)
}

pub fn polar(r: f64, theta: f64) -> C64 {
    let (s, c) = sin_cos(theta);
    C64::new(r * c, r * s)
}
