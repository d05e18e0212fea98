//! Numbers in the files: writing an `f64` exactly as `{}` prints it and reading a field exactly
//! as `str::parse::<f64>` does, fast (a 25 000-number recording is read or written in ≤ 0.5 ms).
//!
//! Both directions have a short-decimal fast path for what recordings hold — forces and times
//! with a few decimals — and fall back to the general algorithms (Żmij's shortest digits, the
//! `zmij` crate; fast-float's correctly rounded parse) for everything else, so the text and the
//! values are those of std in every case (the tests below compare them on a million bit
//! patterns).

/// Appends `x` as the files write it: exactly the text of `{}` (the shortest decimal that
/// parses back to the same `f64`, never in exponent notation: `0.6`, `12.3456`, `1`, `-0`,
/// `0.0000001`, `100000000000000000000`), formatted fast: a short decimal directly, anything
/// else from Żmij's shortest digits, placed here without an exponent. Non-finite values print
/// as `{}` does (`NaN`, `inf`, `-inf`).
pub fn write_number(out: &mut Vec<u8>, x: f64) {
    if write_short_decimal(out, x) {
        return;
    }
    // Where two shortest candidates are equally close to `x`, Żmij and `{}` may pick different
    // ones; those rare numbers (and non-finite ones) take `{}` itself.
    if !(x.is_finite() && tie_free(x)) {
        out.extend_from_slice(x.to_string().as_bytes());
        return;
    }
    let mut shortest = zmij::Buffer::new();
    let text = shortest.format_finite(x).as_bytes();
    let (sign, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    if sign {
        out.push(b'-');
    }
    // Żmij writes `d.ddd`, `ddd`, `0.000ddd`, or `d.ddde±xx` / `de±xx` (`.0` tolerated).
    // (An exponent has at most 3 digits and its sign: look at the last 5 bytes only.)
    let tail = text.len().saturating_sub(5);
    let e_at = text
        .get(tail..)
        .and_then(|t| t.iter().position(|&b| b == b'e'));
    let Some(k) = e_at.map(|p| tail + p) else {
        // Plain: `{}` drops a trailing `.0`.
        out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
        return;
    };
    let (mantissa, e) = text.split_at(k);
    let exp = std::str::from_utf8(e.get(1..).unwrap_or(&[]))
        .ok()
        .and_then(|e| e.parse::<i64>().ok())
        .unwrap_or(0);
    // Digits d1 d2 … dn (at most 17) with the point after d1, times 10^exp.
    let mut digits = [0u8; 24];
    let mut n = 0;
    for &b in mantissa.iter().filter(|&&b| b != b'.') {
        if let Some(d) = digits.get_mut(n) {
            *d = b;
            n += 1;
        }
    }
    let digits = digits.get(..n).unwrap_or(&[]);
    // The point sits after `point` digits (≤ 0: leading zeros; ≥ n: trailing zeros).
    let point = 1 + exp;
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', point.unsigned_abs() as usize));
        out.extend_from_slice(digits);
    } else if point as usize >= digits.len() {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    } else {
        let (int, frac) = digits.split_at(point as usize);
        out.extend_from_slice(int);
        out.push(b'.');
        out.extend_from_slice(frac);
    }
}

/// Whether the shortest round-trip digits of finite `x` cannot tie: a tie needs the exact
/// binary value to be a decimal of n + 1 ≤ 18 significant digits ending in 5 (n ≤ 17, the
/// shortest length). `x = m·2^q` with m odd has, for q < 0, the exact decimal `m·5^(−q)·10^q`,
/// of ≥ 19 digits when `m·5^(−q)` ≥ 1e18 (always for −q > 26); integers below 2^53 are their own
/// shortest digits. Everything else (short dyadic fractions like 0.5 or 1.25, integers from
/// 2^53) is reported as possibly tied.
fn tie_free(x: f64) -> bool {
    if x == 0.0 {
        return true;
    }
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    let fraction = bits & ((1u64 << 52) - 1);
    let (m, q) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    let tz = m.trailing_zeros();
    let (m, q) = (m >> tz, q + i64::from(tz));
    if q >= 0 {
        return x.abs() < 9_007_199_254_740_992.0; // 2^53
    }
    if q < -26 {
        return true;
    }
    let pow5 = POW5_U64
        .get(q.unsigned_abs() as usize)
        .copied()
        .unwrap_or(u64::MAX);
    u128::from(m) * u128::from(pow5) >= 1_000_000_000_000_000_000
}

/// Parses a CSV field as std's `str::parse::<f64>` does, fast: the same grammar and the same
/// (correctly rounded) value. `None` when it is not a finite number; the caller then reads the
/// field again the slow way for the error.
#[inline]
pub fn parse_finite(field: &[u8]) -> Option<f64> {
    match fast_float2::parse::<f64, _>(field) {
        Ok(v) if v.is_finite() => Some(v),
        _ => None,
    }
}

/// Decimals the short-decimal writer tries (9: ns resolution of a time in µs, nN of a force in N).
const SHORT_DECIMALS: usize = 9;
/// `10^SHORT_DECIMALS`.
const SHORT_SCALE: f64 = 1e9;
/// Below this magnitude `x·10^9` stays below 10^15, so that its digits (at most 15, DBL_DIG)
/// are the unique shortest ones.
const SHORT_LIMIT: f64 = 1e6;
/// Exact powers of ten (10^0 … 10^22 are exact in f64).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Writes `x` when it is a decimal `m·10^−k` with k ≤ 9 and |m| < 10^15 that parses back to
/// `x` (`m / 10^k`, correctly rounded, equals `x`), and returns whether it did. Such a decimal
/// with trailing zeros stripped is `x`'s shortest round-trip text: two different decimals of at
/// most 15 significant digits never parse to the same `f64`, so no shorter (or equally short)
/// other decimal can. Zero prints as `0` or `-0`. Four decimals are tried first (what a
/// recording's forces and a 0.2 µs time base have), then nine.
#[inline]
fn write_short_decimal(out: &mut Vec<u8>, x: f64) -> bool {
    let a = x.abs();
    if a == 0.0 {
        out.extend_from_slice(if x.is_sign_negative() { b"-0" } else { b"0" });
        return true;
    }
    if a >= SHORT_LIMIT || a.is_nan() {
        return false;
    }
    for (k, scale) in [(4, 1e4), (SHORT_DECIMALS, SHORT_SCALE)] {
        // |a·10^k − m| ≤ 0.23 for any such decimal m·10^−k, so rounding finds m if it exists.
        // (`+ 0.5` and a truncating cast, not `round`, a libm call on baseline x86-64; i64,
        // whose conversions are single instructions.)
        let m = (a * scale + 0.5) as i64;
        if m as f64 / scale == a {
            write_decimal(out, m, k, x.is_sign_negative());
            return true;
        }
    }
    false
}

/// Appends `±m·10^−k` (0 < m < 10^15, k ≤ 9) without trailing zeros, in one fixed-size copy.
#[inline]
fn write_decimal(out: &mut Vec<u8>, m: i64, mut k: usize, negative: bool) {
    let mut m = m.unsigned_abs();
    while k > 0 && m.is_multiple_of(10) {
        m /= 10;
        k -= 1;
    }
    // The text's length: sign, the digits (at least k + 1: `0.` and zeros below 1), the point.
    let digits = decimal_digits(m).max(k + 1);
    let len = usize::from(negative) + digits + usize::from(k > 0);
    let mut text = [b'0'; 32];
    text[0] = b'-';
    // Digits right to left, the point after the k-th.
    let mut p = len;
    for written in 0..digits {
        if written == k && k > 0 {
            p -= 1;
            text[p] = b'.';
        }
        p -= 1;
        text[p] = b'0' + (m % 10) as u8;
        m /= 10;
    }
    let start = out.len();
    out.extend_from_slice(&text);
    out.truncate(start + len);
}

/// The number of decimal digits of `m` (1 for 0).
#[inline]
fn decimal_digits(m: u64) -> usize {
    // ⌊log10 m⌋ from ⌊log2 m⌋ (1233/4096 ≈ log10 2), then one correction.
    let log2 = 63 - (m | 1).leading_zeros() as usize;
    let guess = ((log2 + 1) * 1233) >> 12;
    guess + usize::from(POW10_U64.get(guess).is_some_and(|&p| m >= p))
}

/// 5^0 … 5^26 (5^26 < 2^64): the exact decimals of negative powers of two, for [`tie_free`].
const POW5_U64: [u64; 27] = powers(5);

/// 10^0 … 10^19.
const POW10_U64: [u64; 20] = powers(10);

/// `base^0 … base^(N−1)`.
const fn powers<const N: usize>(base: u64) -> [u64; N] {
    let mut t = [1u64; N];
    let mut i = 1;
    while i < N {
        t[i] = t[i - 1] * base;
        i += 1;
    }
    t
}

/// Reads the number field that starts at `bytes[*pos]` (spaces and tabs around it allowed) and
/// moves `*pos` to the byte after it: a `,`, `\n`, `\r` or the end. The value is exactly
/// `str::parse::<f64>`'s; `None` when the field is not a finite number. Fast path: up to 18
/// digits with an optional sign and point, `m / 10^k` with m ≤ 2^53 and k ≤ 22 (exact operands,
/// one correctly rounded division: Clinger's fast path); anything else (exponents, long digit
/// strings, bad text) goes through [`parse_finite`].
#[inline]
pub(super) fn parse_field_at(bytes: &[u8], pos: &mut usize) -> Option<f64> {
    let blank = |b: Option<&u8>| matches!(b, Some(b' ' | b'\t'));
    let mut i = *pos;
    while blank(bytes.get(i)) {
        i += 1;
    }
    let start = i;
    let negative = match bytes.get(i) {
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        _ => false,
    };
    // The digits before and after the point into m (at most 19, so m cannot overflow).
    let mut m = 0u64;
    let mut digits = accumulate_digits(bytes.get(i..).unwrap_or(&[]), &mut m, 19);
    i += digits;
    let mut decimals = 0;
    if bytes.get(i) == Some(&b'.') {
        i += 1;
        decimals = accumulate_digits(bytes.get(i..).unwrap_or(&[]), &mut m, 19 - digits);
        digits += decimals;
        i += decimals;
    }
    let mut end = i;
    while blank(bytes.get(end)) {
        end += 1;
    }
    let terminated = matches!(bytes.get(end), None | Some(b',' | b'\n' | b'\r'));
    if terminated && digits > 0 && digits < 19 && m <= 1 << 53 && decimals < POW10.len() {
        let v = m as f64 / POW10[decimals];
        *pos = end;
        return Some(if negative { -v } else { v });
    }
    let len = bytes
        .get(start..)?
        .iter()
        .position(|&b| matches!(b, b',' | b'\n' | b'\r'))
        .unwrap_or(bytes.len() - start);
    *pos = start + len;
    parse_finite(trim(bytes.get(start..start + len)?))
}

/// Appends the leading ASCII digits of `s` (at most `limit`) to `m` and returns how many.
#[inline(always)]
fn accumulate_digits(s: &[u8], m: &mut u64, limit: usize) -> usize {
    let mut n = 0;
    for &b in s.iter().take(limit) {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *m = *m * 10 + u64::from(d);
        n += 1;
    }
    n
}

/// A field without the spaces and tabs around it.
pub(super) fn trim(f: &[u8]) -> &[u8] {
    let start = f
        .iter()
        .position(|&b| b != b' ' && b != b'\t')
        .unwrap_or(f.len());
    let end = f
        .iter()
        .rposition(|&b| b != b' ' && b != b'\t')
        .map_or(start, |e| e + 1);
    f.get(start..end).unwrap_or(&[])
}

#[cfg(test)]
mod fast_io_tests {
    use super::{
        parse_field_at, parse_finite, write_number, write_short_decimal, SHORT_DECIMALS,
        SHORT_LIMIT,
    };

    /// A deterministic stream of f64 bit patterns (xorshift64*).
    fn bits(n: usize) -> impl Iterator<Item = u64> {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        (0..n).map(move |_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            s.wrapping_mul(0x2545_F491_4F6C_DD1D)
        })
    }

    fn formatted(x: f64) -> String {
        let mut out = Vec::new();
        write_number(&mut out, x);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn numbers_print_exactly_as_display() {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.6,
            12.3456,
            0.1,
            1e-7,
            1e-5,
            1e-4,
            123456.0,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1.5e300,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            0.30000000000000004,
            1234567890123456789.0,
            9007199254740993.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            2.5e-3,
            -7.25e-12,
            1e100,
        ];
        for x in special {
            assert_eq!(formatted(x), format!("{x}"), "{x:e}");
        }
        for b in bits(1_000_000) {
            let x = f64::from_bits(b);
            assert_eq!(formatted(x), format!("{x}"), "{b:#x}");
            // Also numbers of the files' sizes: forces and times with few digits.
            let y = (x.abs().fract() * 1e4).round() / 1e4 * if b & 1 == 0 { 1.0 } else { -37.0 };
            assert_eq!(formatted(y), format!("{y}"), "{y:e}");
        }
    }

    #[test]
    fn fields_parse_exactly_as_std() {
        let cases = [
            "0", "-0", "+0", "1", "+1", "-1", "1.", ".5", "-.5", "+.5", ".", "-", "+", "", "e5",
            "1e5", "1E5", "1e+5", "1e-5", "1e", "1e+", "1.5e", "1..5", "1.5.", "0x10", "1_000",
            "inf", "-inf", "+inf", "Infinity", "INF", "nan", "NaN", "+nan", "-nan", "infinity",
            "1e400", "-1e400", "1e-400", "00012.5000", "1,5", " 1", "1 ", "1d", "1f", "١",
            "12.3456", "0.6000000000000001", "2.2250738585072011e-308", "4.9e-324",
            "179769313486231570000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
        ];
        for c in cases {
            let std = c.parse::<f64>().ok().filter(|v| v.is_finite());
            assert_eq!(
                parse_finite(c.as_bytes()).map(f64::to_bits),
                std.map(f64::to_bits),
                "{c:?}"
            );
        }
        for b in bits(200_000) {
            let x = f64::from_bits(b);
            for text in [format!("{x}"), format!("{x:e}"), format!("{x:.3}")] {
                let std = text.parse::<f64>().ok().filter(|v| v.is_finite());
                assert_eq!(
                    parse_finite(text.as_bytes()).map(f64::to_bits),
                    std.map(f64::to_bits),
                    "{text:?}"
                );
            }
        }
    }

    /// Decimals of every length and scale print as `{}` does, across the short-decimal path's
    /// limits (9 decimals, |x| < 1e6) and around them.
    #[test]
    fn short_decimals_print_exactly_as_display() {
        let pow = |k: u32| 10f64.powi(k as i32);
        for (i, b) in bits(400_000).enumerate() {
            let digits = 1 + (b % 17) as u32;
            let m = (b >> 8) % 10u64.pow(digits);
            let k = ((b >> 5) % 14) as u32;
            let x = m as f64 / pow(k) * if i % 2 == 0 { 1.0 } else { -1.0 };
            assert_eq!(formatted(x), format!("{x}"), "{m} e-{k}");
            // Within its limits the short path finds every such decimal.
            if m > 0 && k <= SHORT_DECIMALS as u32 && x.abs() < SHORT_LIMIT {
                assert!(write_short_decimal(&mut Vec::new(), x), "{m} e-{k}");
            }
            let near = f64::from_bits(x.to_bits() + 1);
            assert_eq!(formatted(near), format!("{near}"), "{near:e}");
        }
        for x in [
            999_999.999_999_999,
            1e6,
            1e6 - 1e-9,
            1e-9,
            1.5e-9,
            5e-10,
            -1e-9,
            0.1 + 0.2,
        ] {
            assert_eq!(formatted(x), format!("{x}"), "{x:e}");
        }
    }

    /// A field read in place gives `str::parse`'s value (or `None`) and stops at the
    /// terminator, whatever follows it.
    #[test]
    fn fields_parse_in_place_as_std() {
        let mut texts: Vec<String> = [
            "0",
            "-0",
            "+0",
            "1.",
            ".5",
            "-.5",
            ".",
            "-",
            "",
            "1e5",
            "1..5",
            "inf",
            "nan",
            "00012.5000",
            "9007199254740993",
            "9007199254740992",
            "123456789012345678",
            "1234567890123456789",
            "0.1000000000000000055511151231257827",
            "1 2",
            "1d",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for b in bits(100_000) {
            let x = f64::from_bits(b);
            texts.push(format!("{x}"));
            texts.push(format!("{:.4}", x.abs().fract() * 1e3));
        }
        for t in &texts {
            let std = t.parse::<f64>().ok().filter(|v| v.is_finite());
            for (pad, end) in [("", ","), (" ", "\t\n"), ("\t", "\r\n"), ("", "")] {
                let field = format!("{pad}{t}{pad}");
                let line = format!("{field}{end}x");
                let line = if end.is_empty() { field.clone() } else { line };
                let mut pos = 0;
                let got = parse_field_at(line.as_bytes(), &mut pos);
                assert_eq!(got.map(f64::to_bits), std.map(f64::to_bits), "{line:?}");
                // Blanks after the field belong to it; the terminator does not.
                let blanks = end
                    .bytes()
                    .take_while(|b| matches!(b, b' ' | b'\t'))
                    .count();
                if got.is_some() {
                    assert_eq!(pos, field.len() + blanks, "{line:?}");
                }
            }
        }
    }
}
