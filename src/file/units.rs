//! Quantities with units in model files: `"30 rpm"`, `"5 mH"`, `"0.5 kg.m2"`.
//!
//! A unit is a product of atoms with optional exponents, `.`, `·`, `*` or a space between
//! them and at most one `/` (`N.m.s/rad`, `kg·m²`, `m/s^2`). Atoms are SI units with the
//! usual prefixes where they make sense (`mH`, `kN`, `ms`, `mΩ`, `km`), and a few others:
//! `rpm` and `r/min` (revolutions per minute, an angular speed), `deg`, `rev`, `%`, `km/h`,
//! `min`, `h`. Angles are dimensionless, as in SI (so `N.m/rad` is `N.m`), but `Hz` counts
//! cycles: a frequency in `Hz` is not an angular speed in `rad/s`; and `%` is a ratio, which
//! the reader does not take for an angle (a 15 % grade is atan(0.15) rad, not 0.15 rad).

use std::f64::consts::PI;

/// The exponents of a quantity's dimension over (m, kg, s, A, cycle, K).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Dimension(pub [i8; 6]);

impl Dimension {
    /// A pure number.
    pub const NONE: Dimension = Dimension([0; 6]);

    /// `self · other^power`, if the exponents stay within range.
    pub(crate) fn times(self, other: Dimension, power: i8) -> Option<Dimension> {
        let mut d = self.0;
        for (a, b) in d.iter_mut().zip(other.0) {
            *a = a.checked_add(b.checked_mul(power)?)?;
        }
        Some(Dimension(d))
    }

    /// `self^power`, if every exponent stays whole and within range (`m2` to the power 0.5
    /// is `m`; `m` to the power 0.5 is none).
    pub(crate) fn power(self, power: f64) -> Option<Dimension> {
        let mut d = self.0;
        for e in &mut d {
            let x = f64::from(*e) * power;
            if (x - x.round()).abs() > 1e-9 || x.abs() > f64::from(i8::MAX) {
                return None;
            }
            *e = x.round() as i8;
        }
        Some(Dimension(d))
    }

    /// A name for messages: "an angular speed", or the SI base units when it has no name.
    pub fn describe(self) -> String {
        if let Some((_, name, _)) = NAMED.iter().find(|(d, _, _)| *d == self.0) {
            return (*name).to_string();
        }
        format!("a quantity in {}", self.base_units())
    }

    /// The coherent SI unit of this dimension, as [`parse_unit`] reads it back with a
    /// factor of 1: the usual one where it has a name (`rad/s`, `N.m`, `kg.m2`), else in
    /// base units (`m^2.kg.s^-3`; cycles as `Hz.s`); `1` for a pure number.
    pub fn si_unit(self) -> String {
        match NAMED.iter().find(|(d, _, _)| *d == self.0) {
            Some((_, _, unit)) => (*unit).to_string(),
            None => self.base_units(),
        }
    }

    fn base_units(self) -> String {
        let [m, kg, s, a, cycle, kelvin] = self.0;
        let mut parts = Vec::new();
        for (name, e) in [
            ("m", m),
            ("kg", kg),
            ("s", s + cycle),
            ("A", a),
            ("Hz", cycle),
            ("K", kelvin),
        ] {
            match e {
                0 => {}
                1 => parts.push(name.to_string()),
                e => parts.push(format!("{name}^{e}")),
            }
        }
        parts.join(".")
    }
}

/// The dimensions with a name, and their usual coherent unit.
const NAMED: &[([i8; 6], &str, &str)] = &[
    ([0, 0, 0, 0, 0, 0], "a pure number", "1"),
    ([1, 0, 0, 0, 0, 0], "a length", "m"),
    ([0, 1, 0, 0, 0, 0], "a mass", "kg"),
    ([0, 0, 1, 0, 0, 0], "a time", "s"),
    ([0, 0, 0, 1, 0, 0], "a current", "A"),
    ([0, 0, -1, 0, 0, 0], "an angular speed", "rad/s"),
    ([0, 0, -1, 0, 1, 0], "a frequency in cycles", "Hz"),
    ([0, 0, -2, 0, 0, 0], "an angular acceleration", "rad/s2"),
    ([1, 0, -1, 0, 0, 0], "a speed", "m/s"),
    ([1, 0, -2, 0, 0, 0], "an acceleration", "m/s2"),
    ([1, 1, -2, 0, 0, 0], "a force", "N"),
    ([2, 1, -2, 0, 0, 0], "a torque or energy", "N.m"),
    ([2, 1, -1, 0, 0, 0], "a rotational damping", "N.m.s/rad"),
    ([2, 1, 0, 0, 0, 0], "a moment of inertia", "kg.m2"),
    ([2, 1, -3, 0, 0, 0], "a power", "W"),
    ([2, 1, -3, -1, 0, 0], "a voltage", "V"),
    ([2, 1, -3, -2, 0, 0], "a resistance", "Ohm"),
    ([-2, -1, 3, 2, 0, 0], "a conductance", "S"),
    ([2, 1, -2, -2, 0, 0], "an inductance", "H"),
    ([-2, -1, 4, 2, 0, 0], "a capacitance", "F"),
    ([2, 1, -2, -1, 0, 0], "a flux linkage (V.s/rad)", "V.s/rad"),
    ([2, 0, 0, 0, 0, 0], "an area", "m2"),
    ([-3, 1, 0, 0, 0, 0], "a density", "kg/m3"),
    ([0, 0, 0, 0, 0, 1], "a temperature", "K"),
    ([2, 1, -2, 0, 0, -1], "a heat capacity", "J/K"),
    ([2, 1, -3, 0, 0, -1], "a thermal conductance", "W/K"),
    ([0, 0, 0, 0, 0, -1], "a temperature coefficient", "1/K"),
];

/// A unit: its dimension and its size in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    /// The dimension.
    pub dimension: Dimension,
    /// One of this unit in coherent SI units (`rpm`: π/30).
    pub factor: f64,
}

/// A quantity that could not be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// The text does not start with a number.
    #[error("'{0}' is not a number with a unit (write e.g. 30, \"30 rpm\" or \"5 mH\")")]
    NotAQuantity(String),
    /// An atom of the unit is not known.
    #[error("unknown unit '{atom}' in '{text}'")]
    UnknownUnit {
        /// The unit text.
        text: String,
        /// The atom not understood.
        atom: String,
    },
}

const BASE: [Dimension; 6] = [
    Dimension([1, 0, 0, 0, 0, 0]),
    Dimension([0, 1, 0, 0, 0, 0]),
    Dimension([0, 0, 1, 0, 0, 0]),
    Dimension([0, 0, 0, 1, 0, 0]),
    Dimension([0, 0, 0, 0, 1, 0]),
    Dimension([0, 0, 0, 0, 0, 1]),
];

fn dim(m: i8, kg: i8, s: i8, a: i8) -> Dimension {
    Dimension([m, kg, s, a, 0, 0])
}

/// An atom without prefix: (name, dimension, factor, takes SI prefixes).
fn atom(name: &str) -> Option<(Dimension, f64, bool)> {
    Some(match name {
        "1" => (Dimension::NONE, 1.0, false),
        "%" => (Dimension::NONE, 0.01, false),
        "rad" => (Dimension::NONE, 1.0, true),
        "deg" | "°" => (Dimension::NONE, PI / 180.0, false),
        "rev" => (Dimension::NONE, 2.0 * PI, false),
        "rpm" => (dim(0, 0, -1, 0), PI / 30.0, false),
        "m" => (BASE[0], 1.0, true),
        "g" => (BASE[1], 1e-3, true),
        "t" => (BASE[1], 1e3, false),
        "s" => (BASE[2], 1.0, true),
        "min" => (BASE[2], 60.0, false),
        "h" => (BASE[2], 3600.0, false),
        "A" => (BASE[3], 1.0, true),
        "K" => (BASE[5], 1.0, true),
        "Hz" => (Dimension([0, 0, -1, 0, 1, 0]), 1.0, true),
        "N" => (dim(1, 1, -2, 0), 1.0, true),
        "J" => (dim(2, 1, -2, 0), 1.0, true),
        "W" => (dim(2, 1, -3, 0), 1.0, true),
        "V" => (dim(2, 1, -3, -1), 1.0, true),
        "Ohm" | "Ω" | "ohm" => (dim(2, 1, -3, -2), 1.0, true),
        "S" => (dim(-2, -1, 3, 2), 1.0, true),
        "H" => (dim(2, 1, -2, -2), 1.0, true),
        "F" => (dim(-2, -1, 4, 2), 1.0, true),
        _ => return None,
    })
}

fn prefix(c: char) -> Option<f64> {
    Some(match c {
        'p' => 1e-12,
        'n' => 1e-9,
        'u' | 'µ' | 'μ' => 1e-6,
        'm' => 1e-3,
        'c' => 1e-2,
        'k' => 1e3,
        'M' => 1e6,
        _ => return None,
    })
}

/// An atom with an optional prefix (`mH`, `kN`; `kg` is the prefixed gram).
fn prefixed(name: &str) -> Option<(Dimension, f64)> {
    if let Some((d, f, _)) = atom(name) {
        return Some((d, f));
    }
    let mut chars = name.chars();
    let p = prefix(chars.next()?)?;
    match atom(chars.as_str()) {
        Some((d, f, true)) => Some((d, p * f)),
        _ => None,
    }
}

/// Splits `m2`, `m^2`, `m-3`, `m²` into the atom and its exponent (`None`: a bad exponent).
fn split_power(factor: &str) -> Option<(&str, i8)> {
    const SUPERSCRIPTS: [(char, i8); 3] = [('²', 2), ('³', 3), ('¹', 1)];
    for (c, e) in SUPERSCRIPTS {
        if let Some(base) = factor.strip_suffix(c) {
            return Some(match base.strip_suffix('⁻') {
                Some(b) => (b, -e),
                None => (base, e),
            });
        }
    }
    if let Some((base, e)) = factor.split_once('^') {
        return Some((base, e.parse().ok()?));
    }
    let body = factor.trim_end_matches(|c: char| c.is_ascii_digit());
    let digits = &factor[body.len()..];
    if body.is_empty() || digits.is_empty() {
        return Some((factor, 1));
    }
    let e: i8 = digits.parse().ok()?;
    Some(match body.strip_suffix('-') {
        Some(b) => (b, -e),
        None => (body, e),
    })
}

/// Parses a unit expression (`"N.m.s/rad"`, `"km/h"`, `"r/min"`).
pub fn parse_unit(text: &str) -> Result<Unit, UnitError> {
    let trimmed = text.trim();
    if trimmed.is_empty() {
        return Ok(Unit {
            dimension: Dimension::NONE,
            factor: 1.0,
        });
    }
    if trimmed == "r/min" || trimmed == "rev/min" {
        return parse_unit("rpm");
    }
    let unknown = |atom: &str| UnitError::UnknownUnit {
        text: text.into(),
        atom: atom.into(),
    };
    let mut unit = Unit {
        dimension: Dimension::NONE,
        factor: 1.0,
    };
    // Powers of ten apart, so that `mm2` is 1e-6 correctly rounded, not 1e-3·1e-3.
    let mut decimal = 0i32;
    let mut parts = trimmed.splitn(2, '/');
    for (part, sign) in parts.by_ref().zip([1i8, -1]) {
        let mut any = false;
        for f in part
            .split(['.', '·', '⋅', '*', ' '])
            .filter(|f| !f.is_empty())
        {
            any = true;
            let (name, power) = split_power(f).ok_or_else(|| unknown(f))?;
            let (d, k) = prefixed(name).ok_or_else(|| unknown(name))?;
            let p = power.checked_mul(sign).ok_or_else(|| unknown(f))?;
            unit.dimension = unit.dimension.times(d, p).ok_or_else(|| unknown(f))?;
            match decimal_exponent(k) {
                Some(e) => decimal += e * i32::from(p),
                None => unit.factor *= k.powi(i32::from(p)),
            }
        }
        if !any {
            return Err(unknown(part));
        }
    }
    unit.factor *= power_of_ten(decimal);
    Ok(unit)
}

/// `10^e`, correctly rounded for `|e| ≤ 22` (where `10^|e|` is exact), else `inf` or 0
/// as it comes.
fn power_of_ten(e: i32) -> f64 {
    let magnitude = 10f64.powi(e.abs());
    if e < 0 {
        1.0 / magnitude
    } else {
        magnitude
    }
}

/// `e` if `factor` is `10^e` (a prefix, `%`, the gram), else `None`.
fn decimal_exponent(factor: f64) -> Option<i32> {
    let e = factor.log10().round();
    let e = (e.abs() <= 22.0).then_some(e as i32)?;
    (power_of_ten(e) == factor).then_some(e)
}

/// `number · factor` for the number written as `text`: where the factor is a power of ten
/// the decimal exponent moves into the text, so that "50 us" is the double nearest 5e-5
/// (as `5e-5` written in SI is), not 50 × 1e-6 one ulp below it.
fn scaled(text: &str, number: f64, factor: f64) -> f64 {
    let Some(e) = decimal_exponent(factor) else {
        return number * factor;
    };
    let (mantissa, exponent) = match text.find(['e', 'E']) {
        Some(at) => (&text[..at], text[at + 1..].parse::<i32>().ok()),
        None => (text, Some(0)),
    };
    exponent
        .and_then(|x| format!("{mantissa}e{}", x.saturating_add(e)).parse().ok())
        .unwrap_or(number * factor)
}

/// The power of `rad` in a unit expression (`rad/s`: 1, `N.m/rad`: −1, `m`: 0). Angles are
/// dimensionless, so this is how a unit that measures an angle is told from a ratio.
pub fn angle_power(text: &str) -> i32 {
    let mut power = 0;
    for (part, sign) in text.trim().splitn(2, '/').zip([1, -1]) {
        for f in part.split(['.', '·', '⋅', '*', ' ']) {
            if let Some((name, p)) = split_power(f) {
                if matches!(name, "rad" | "deg" | "°" | "rev" | "rpm") {
                    power += sign * i32::from(p);
                }
            }
        }
    }
    power
}

/// A number with a unit, read from a string.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// The value in coherent SI units.
    pub si: f64,
    /// The number as written, in the unit written.
    pub number: f64,
    /// The decimal places of the number as written (`2.50`: 2, `1e-3`: 3, `30`: 0).
    pub decimals: u32,
    /// The unit written, if any.
    pub unit: Option<(String, Unit)>,
}

/// Reads `"30 rpm"`, `"5mH"`, `"-1.5e-3 H"` or a bare `"30"`.
pub fn parse_quantity(text: &str) -> Result<Quantity, UnitError> {
    let t = text.trim();
    let end = number_end(t);
    let value: f64 = t[..end]
        .parse()
        .map_err(|_| UnitError::NotAQuantity(text.into()))?;
    let decimals = decimals(&t[..end]);
    let rest = t[end..].trim();
    if rest.is_empty() {
        return Ok(Quantity {
            si: value,
            number: value,
            decimals,
            unit: None,
        });
    }
    let unit = parse_unit(rest)?;
    Ok(Quantity {
        si: scaled(&t[..end], value, unit.factor),
        number: value,
        decimals,
        unit: Some((rest.to_string(), unit)),
    })
}

/// The decimal places of a decimal number's text: its fraction's digits less its exponent.
fn decimals(number: &str) -> u32 {
    let (mantissa, exponent) = number
        .split_once(['e', 'E'])
        .map_or((number, 0), |(m, e)| (m, e.parse::<i64>().unwrap_or(0)));
    let fraction = mantissa.split_once('.').map_or(0, |(_, f)| f.len() as i64);
    (fraction - exponent).clamp(0, i64::from(u32::MAX)) as u32
}

/// The length of the leading decimal number of `t`.
pub(crate) fn number_end(t: &str) -> usize {
    let b = t.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
        i += 1;
    }
    // An exponent only if digits follow (so "5 m" keeps its unit, "1e-3 H" its exponent).
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            i = j;
        }
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    fn si(text: &str) -> f64 {
        parse_quantity(text).unwrap().si
    }

    #[test]
    fn conversions() {
        assert!((si("30 rpm") - PI).abs() < 1e-12);
        assert!((si("30 r/min") - PI).abs() < 1e-12);
        assert!((si("180 deg") - PI).abs() < 1e-12);
        assert!((si("36 km/h") - 10.0).abs() < 1e-12);
        assert!((si("5 mH") - 5e-3).abs() < 1e-15);
        assert!((si("50 mΩ") - 0.05).abs() < 1e-15);
        assert!((si("50 mOhm") - 0.05).abs() < 1e-15);
        assert!((si("15 %") - 0.15).abs() < 1e-15);
        assert!((si("10 ms") - 0.01).abs() < 1e-15);
        assert!((si("1.5e-3 H") - 1.5e-3).abs() < 1e-15);
        assert!((si("2kN") - 2000.0).abs() < 1e-12);
        assert_eq!(si("7"), 7.0);
        let places = |t: &str| parse_quantity(t).unwrap().decimals;
        assert_eq!(
            [
                places("30"),
                places("2.50 mH"),
                places("1e-3"),
                places("2.5e-4 s"),
                places("1e3")
            ],
            [0, 2, 3, 5, 0]
        );
        assert_eq!(parse_quantity("30 rpm").unwrap().number, 30.0);
    }

    #[test]
    fn decimal_units_give_the_double_nearest_the_value_written() {
        // As the number written in SI would read: 50 × 1e-6 is one ulp below 5e-5.
        for (written, value) in [
            ("50 us", 5e-5),
            ("0.1 ms", 1e-4),
            ("3 mm2", 3e-6),
            ("1.5e-3 kH", 1.5),
            ("20 %", 0.2),
            ("2.5 g", 2.5e-3),
            ("-7E2 mN", -0.7),
            ("+4 cm", 0.04),
            ("1 km/ms", 1e6),
        ] {
            assert_eq!(si(written), value, "{written}");
        }
        // Other factors multiply.
        assert_eq!(si("3 min"), 180.0);
        assert_eq!(si("1 rpm"), PI / 30.0);
    }

    #[test]
    fn dimensions() {
        let d = |u: &str| parse_unit(u).unwrap().dimension;
        assert_eq!(d("kg.m2"), d("kg·m²"));
        assert_eq!(d("kg.m2"), d("kg*m^2"));
        assert_eq!(d("N.m"), d("J"));
        assert_eq!(d("N.m/rad"), d("N.m"));
        assert_eq!(d("rpm"), d("rad/s"));
        assert_eq!(d("V.s/rad"), d("N.m/A"));
        assert_eq!(d("m/s2"), d("m/s^2"));
        assert_ne!(d("Hz"), d("rad/s"));
        assert_eq!(d("1/s"), d("rad/s"));
        assert_eq!(d("Ohm"), d("V/A"));
        assert_eq!(d("S"), d("A/V"));
        assert_eq!(d("kg/m3"), parse_unit("kg.m-3").unwrap().dimension);
        assert_eq!(angle_power("rad"), 1);
        assert_eq!(angle_power("rad/s2"), 1);
        assert_eq!(angle_power("N.m/rad"), -1);
        assert_eq!(angle_power("%"), 0);
        assert_eq!(angle_power("1"), 0);
    }

    #[test]
    fn the_si_unit_of_a_dimension_reads_back_as_it() {
        for unit in [
            "kg.m2",
            "V.s/rad",
            "rpm",
            "Hz",
            "N.m.s/rad",
            "F",
            "kg/m3",
            "Hz.s",
            "1",
        ] {
            let d = parse_unit(unit).unwrap().dimension;
            let back = parse_unit(&d.si_unit()).unwrap();
            assert_eq!(
                (back.dimension, back.factor),
                (d, 1.0),
                "{unit}: {}",
                d.si_unit()
            );
        }
        let si = |u: &str| parse_unit(u).unwrap().dimension.si_unit();
        assert_eq!(si("kg.m2/s2"), "N.m");
        assert_eq!(si("kg.m2/s"), "N.m.s/rad");
        assert_eq!(si("kg.m3"), "m^3.kg");
        assert_eq!(si("Hz/s"), "s^-1.Hz");
        let m2 = parse_unit("m2").unwrap().dimension;
        assert_eq!(m2.power(0.5), Some(parse_unit("m").unwrap().dimension));
        assert_eq!(parse_unit("m").unwrap().dimension.power(0.5), None);
    }

    #[test]
    fn errors() {
        assert!(matches!(
            parse_quantity("fast"),
            Err(UnitError::NotAQuantity(_))
        ));
        assert!(matches!(
            parse_quantity("3 parsecs"),
            Err(UnitError::UnknownUnit { .. })
        ));
        assert!(matches!(
            parse_quantity("3 kmin"),
            Err(UnitError::UnknownUnit { .. })
        ));
        for overflowing in ["1 m^100.m^100", "1 1/m^-128", "1 m^-128.m^-1"] {
            assert!(parse_quantity(overflowing).is_err(), "{overflowing}");
        }
    }
}
