//! Physical quantities with units: `1 kg`, `40 N*s/m`, `1000 N/(m*s)`, `1 ms`, `50 mJ`.
//!
//! A unit expression is a product of atoms, each with an optional SI prefix and an optional
//! integer power: `atom := prefix? base ('^' int)?`, combined with `*` (or `·`, or a space) and
//! `/` (which divides by the next factor only; use parentheses for more: `N/(m*s)`).
//! Base units: `m`, `s`, `g`, `N`, `J`, `W`, `Hz`, `min`, `h`, and `1` (dimensionless).
//! Prefixes: `n`, `u`/`µ`, `m`, `c`, `k`, `M`. An atom that is a base unit as written is never
//! read as prefix + unit (`m` is metre, `min` is minute).
//!
//! Powers of ten are applied to the number's decimal exponent *textually* before it is parsed,
//! so `1 ms` is exactly the literal `1e-3` and `50 mJ` exactly `0.05` (no rounding from
//! multiplying by 0.001).

use std::fmt;

/// Exponents of kg, m, s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dim(pub [i8; 3]);

impl Dim {
    /// Dimensionless.
    pub const ONE: Dim = Dim([0, 0, 0]);
    /// kg.
    pub const MASS: Dim = Dim([1, 0, 0]);
    /// m.
    pub const LENGTH: Dim = Dim([0, 1, 0]);
    /// s.
    pub const TIME: Dim = Dim([0, 0, 1]);
    /// 1/s.
    pub const RATE: Dim = Dim([0, 0, -1]);
    /// m/s.
    pub const VELOCITY: Dim = Dim([0, 1, -1]);
    /// N = kg·m/s².
    pub const FORCE: Dim = Dim([1, 1, -2]);
    /// J = N·m.
    pub const ENERGY: Dim = Dim([1, 2, -2]);
    /// N/m.
    pub const STIFFNESS: Dim = Dim([1, 0, -2]);
    /// N·s/m.
    pub const DAMPING: Dim = Dim([1, 0, -1]);
    /// N/(m·s).
    pub const INTEGRAL_GAIN: Dim = Dim([1, 0, -3]);
    /// kg·m/s.
    pub const MOMENTUM: Dim = Dim([1, 1, -1]);
    /// W.
    pub const POWER: Dim = Dim([1, 2, -3]);

    fn mul(self, o: Dim, sign: i8) -> Dim {
        let mut d = self.0;
        for (a, b) in d.iter_mut().zip(o.0) {
            *a += sign * b;
        }
        Dim(d)
    }
    fn pow(self, p: i8) -> Dim {
        Dim(self.0.map(|e| e * p))
    }

    /// The SI unit written for messages, e.g. `N*s/m`.
    pub fn si_unit(self) -> String {
        let named = [
            (Dim::ONE, "1"),
            (Dim::MASS, "kg"),
            (Dim::LENGTH, "m"),
            (Dim::TIME, "s"),
            (Dim::RATE, "1/s"),
            (Dim::VELOCITY, "m/s"),
            (Dim::FORCE, "N"),
            (Dim::ENERGY, "J"),
            (Dim::STIFFNESS, "N/m"),
            (Dim::DAMPING, "N*s/m"),
            (Dim::INTEGRAL_GAIN, "N/(m*s)"),
            (Dim::MOMENTUM, "kg*m/s"),
            (Dim::POWER, "W"),
        ];
        if let Some((_, n)) = named.iter().find(|(d, _)| *d == self) {
            return (*n).to_string();
        }
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (e, u) in self.0.iter().zip(["kg", "m", "s"]) {
            let t = |p: i8| {
                if p == 1 {
                    u.to_string()
                } else {
                    format!("{u}^{p}")
                }
            };
            match e.cmp(&0) {
                std::cmp::Ordering::Greater => num.push(t(*e)),
                std::cmp::Ordering::Less => den.push(t(-e)),
                std::cmp::Ordering::Equal => {}
            }
        }
        let n = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        match den.len() {
            0 => n,
            1 => format!("{n}/{}", den[0]),
            _ => format!("{n}/({})", den.join("*")),
        }
    }

    /// What the dimension is called, e.g. `mass`.
    pub fn name(self) -> &'static str {
        match self {
            Dim::ONE => "dimensionless",
            Dim::MASS => "mass",
            Dim::LENGTH => "length",
            Dim::TIME => "time",
            Dim::RATE => "rate",
            Dim::VELOCITY => "velocity",
            Dim::FORCE => "force",
            Dim::ENERGY => "energy",
            Dim::STIFFNESS => "stiffness",
            Dim::DAMPING => "damping",
            Dim::INTEGRAL_GAIN => "integral gain",
            Dim::MOMENTUM => "momentum",
            Dim::POWER => "power",
            _ => "quantity",
        }
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} [{}]", self.name(), self.si_unit())
    }
}

/// A parsed unit: dimension and scale to SI (`10^pow10 · factor`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    /// Physical dimension.
    pub dim: Dim,
    /// Decimal exponent of the scale.
    pub pow10: i32,
    /// Non-decimal factor of the scale (60 for `min`).
    pub factor: f64,
}

impl Unit {
    const fn base(dim: Dim, pow10: i32, factor: f64) -> Unit {
        Unit { dim, pow10, factor }
    }
    fn mul(self, o: Unit, sign: i8) -> Unit {
        Unit {
            dim: self.dim.mul(o.dim, sign),
            pow10: self.pow10 + i32::from(sign) * o.pow10,
            factor: if sign > 0 {
                self.factor * o.factor
            } else {
                self.factor / o.factor
            },
        }
    }
    fn pow(self, p: i8) -> Unit {
        Unit {
            dim: self.dim.pow(p),
            pow10: self.pow10 * i32::from(p),
            factor: self.factor.powi(i32::from(p)),
        }
    }
}

/// Why a unit or quantity did not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// The text does not start with a number.
    #[error("`{0}` is not a number with a unit (expected e.g. `1.5 kg`)")]
    NotANumber(String),
    /// Unknown unit atom.
    #[error(
        "unknown unit `{0}` (known: m, s, g, N, J, W, Hz, min, h with prefixes n, u, m, c, k, M)"
    )]
    UnknownUnit(String),
    /// Malformed unit expression.
    #[error("malformed unit `{0}`: {1}")]
    Malformed(String, &'static str),
}

/// The unit names of one atom (a base unit with or without a prefix: `kg`, `ms`, `µs`, `kN`)
/// whose dimension is `dim`, in a fixed order. For schemas: a quantity of that dimension
/// written as one atom must use one of these.
pub fn atoms_of(dim: Dim) -> Vec<String> {
    const BASES: [&str; 9] = ["m", "s", "g", "N", "J", "W", "Hz", "min", "h"];
    const PREFIXES: [&str; 8] = ["", "n", "u", "µ", "m", "c", "k", "M"];
    let mut out = Vec::new();
    for b in BASES {
        for p in PREFIXES {
            let name = format!("{p}{b}");
            if atom(&name).is_some_and(|u| u.dim == dim) && !out.contains(&name) {
                out.push(name);
            }
        }
    }
    out
}

fn atom(name: &str) -> Option<Unit> {
    let base = |n: &str| -> Option<Unit> {
        Some(match n {
            "m" => Unit::base(Dim::LENGTH, 0, 1.0),
            "s" => Unit::base(Dim::TIME, 0, 1.0),
            "g" => Unit::base(Dim::MASS, -3, 1.0),
            "N" => Unit::base(Dim::FORCE, 0, 1.0),
            "J" => Unit::base(Dim::ENERGY, 0, 1.0),
            "W" => Unit::base(Dim::POWER, 0, 1.0),
            "Hz" => Unit::base(Dim::RATE, 0, 1.0),
            "min" => Unit::base(Dim::TIME, 0, 60.0),
            "h" => Unit::base(Dim::TIME, 0, 3600.0),
            "1" => Unit::base(Dim::ONE, 0, 1.0),
            _ => return None,
        })
    };
    if let Some(u) = base(name) {
        return Some(u);
    }
    let (p, rest) = if let Some(r) = name.strip_prefix('µ') {
        (-6, r)
    } else {
        let mut cs = name.chars();
        let c = cs.next()?;
        let p = match c {
            'n' => -9,
            'u' => -6,
            'm' => -3,
            'c' => -2,
            'k' => 3,
            'M' => 6,
            _ => return None,
        };
        (p, cs.as_str())
    };
    if rest == "1" || rest == "min" || rest == "h" {
        return None;
    }
    let mut u = base(rest)?;
    u.pow10 += p;
    Some(u)
}

struct P<'a> {
    s: &'a [u8],
    i: usize,
    text: &'a str,
}

impl P<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i] == b' ' {
            self.i += 1;
        }
    }
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }
    fn expr(&mut self) -> Result<Unit, UnitError> {
        let mut u = self.factor()?;
        loop {
            self.skip_ws();
            match self.peek() {
                None | Some(b')') => return Ok(u),
                Some(b'*') => {
                    self.i += 1;
                    u = u.mul(self.factor()?, 1);
                }
                Some(b'/') => {
                    self.i += 1;
                    u = u.mul(self.factor()?, -1);
                }
                _ if self.text[self.i..].starts_with('·') => {
                    self.i += '·'.len_utf8();
                    u = u.mul(self.factor()?, 1);
                }
                _ => u = u.mul(self.factor()?, 1),
            }
        }
    }
    fn factor(&mut self) -> Result<Unit, UnitError> {
        self.skip_ws();
        let u = if self.peek() == Some(b'(') {
            self.i += 1;
            let u = self.expr()?;
            if self.peek() != Some(b')') {
                return Err(UnitError::Malformed(self.text.into(), "unbalanced `(`"));
            }
            self.i += 1;
            u
        } else {
            let start = self.i;
            while self.i < self.s.len() {
                let rest = &self.text[self.i..];
                let c = rest.chars().next().unwrap_or(' ');
                if c.is_alphabetic() || (c == '1' && self.i == start) {
                    self.i += c.len_utf8();
                    if c == '1' {
                        break;
                    }
                } else {
                    break;
                }
            }
            let name = &self.text[start..self.i];
            if name.is_empty() {
                return Err(UnitError::Malformed(
                    self.text.into(),
                    "expected a unit name",
                ));
            }
            atom(name).ok_or_else(|| UnitError::UnknownUnit(name.into()))?
        };
        // power: ^int or superscript ² ³
        if self.peek() == Some(b'^') {
            self.i += 1;
            let start = self.i;
            if self.peek() == Some(b'-') {
                self.i += 1;
            }
            while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                self.i += 1;
            }
            let p: i8 = self.text[start..self.i].parse().map_err(|_| {
                UnitError::Malformed(self.text.into(), "expected an integer power after `^`")
            })?;
            return Ok(u.pow(p));
        }
        for (sup, p) in [('²', 2), ('³', 3)] {
            if self.text[self.i..].starts_with(sup) {
                self.i += sup.len_utf8();
                return Ok(u.pow(p));
            }
        }
        Ok(u)
    }
}

/// Parse a unit expression such as `N*s/m`.
pub fn parse_unit(text: &str) -> Result<Unit, UnitError> {
    let mut p = P {
        s: text.as_bytes(),
        i: 0,
        text,
    };
    let u = p.expr()?;
    if p.i != text.len() {
        return Err(UnitError::Malformed(text.into(), "unbalanced `)`"));
    }
    Ok(u)
}

/// A number with its unit text, split apart: `"1.5e3 N/m"` → (`"1.5e3"`, `"N/m"`).
fn split_number(text: &str) -> Option<(&str, &str)> {
    let t = text.trim();
    let b = t.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let digits_start = i;
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
        i += 1;
    }
    if i == digits_start {
        return None;
    }
    // exponent: e/E followed by optional sign and at least one digit
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let ds = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j > ds {
            i = j;
        }
    }
    Some((&t[..i], t[i..].trim()))
}

/// Apply `10^pow10` to a decimal literal textually and parse it.
fn scale_literal(num: &str, pow10: i32) -> Option<f64> {
    let (mant, exp) = match num.find(['e', 'E']) {
        Some(k) => (&num[..k], num[k + 1..].parse::<i32>().ok()?),
        None => (num, 0),
    };
    format!("{mant}e{}", exp + pow10).parse::<f64>().ok()
}

/// A parsed quantity in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    /// Value in SI units.
    pub si: f64,
    /// Dimension.
    pub dim: Dim,
    /// Whether the text had a unit at all.
    pub had_unit: bool,
}

/// Parse `"1 kg"` / `"40 N*s/m"` / `"3"` into SI.
pub fn parse_quantity(text: &str) -> Result<Quantity, UnitError> {
    let (num, unit) = split_number(text).ok_or_else(|| UnitError::NotANumber(text.into()))?;
    if unit.is_empty() {
        let si = num
            .parse::<f64>()
            .map_err(|_| UnitError::NotANumber(text.into()))?;
        return Ok(Quantity {
            si,
            dim: Dim::ONE,
            had_unit: false,
        });
    }
    let u = parse_unit(unit)?;
    let v = scale_literal(num, u.pow10).ok_or_else(|| UnitError::NotANumber(text.into()))?;
    Ok(Quantity {
        si: v * u.factor,
        dim: u.dim,
        had_unit: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(s: &str) -> (f64, Dim) {
        let q = parse_quantity(s).unwrap();
        (q.si, q.dim)
    }

    #[test]
    fn units_convert_exactly_to_si() {
        assert_eq!(q("1 kg"), (1.0, Dim::MASS));
        assert_eq!(q("500 g"), (0.5, Dim::MASS));
        assert_eq!(q("1 ms"), (1e-3, Dim::TIME));
        assert_eq!(q("50 mJ"), (0.05, Dim::ENERGY));
        assert_eq!(q("0.1 ms"), (1e-4, Dim::TIME));
        assert_eq!(q("1 cm"), (0.01, Dim::LENGTH));
        assert_eq!(q("2 min"), (120.0, Dim::TIME));
        assert_eq!(q("40 N*s/m"), (40.0, Dim::DAMPING));
        assert_eq!(q("40 N·s/m"), (40.0, Dim::DAMPING));
        assert_eq!(q("1000 N/(m*s)"), (1000.0, Dim::INTEGRAL_GAIN));
        assert_eq!(q("1000 N/m/s"), (1000.0, Dim::INTEGRAL_GAIN));
        assert_eq!(q("400 N/m"), (400.0, Dim::STIFFNESS));
        assert_eq!(q("1 kg*m^2/s^2"), (1.0, Dim::ENERGY));
        assert_eq!(q("1 kg m²/s²"), (1.0, Dim::ENERGY));
        assert_eq!(q("20 1/s"), (20.0, Dim::RATE));
        assert_eq!(q("1 kHz"), (1000.0, Dim::RATE));
        assert_eq!(q("2 mm/s"), (2e-3, Dim::VELOCITY));
        assert_eq!(q("1.5e3 N"), (1500.0, Dim::FORCE));
        assert_eq!(q("1.5e-3 km"), (1.5, Dim::LENGTH));
        assert_eq!(q("-2 m"), (-2.0, Dim::LENGTH));
        assert_eq!(q("0.05"), (0.05, Dim::ONE));
        assert_eq!(q("3 kg*m/s"), (3.0, Dim::MOMENTUM));
    }

    #[test]
    fn bad_units_are_named() {
        assert_eq!(
            parse_quantity("1 furlong"),
            Err(UnitError::UnknownUnit("furlong".into()))
        );
        assert!(matches!(
            parse_quantity("1 N/(m"),
            Err(UnitError::Malformed(..))
        ));
        assert!(matches!(
            parse_quantity("kg"),
            Err(UnitError::NotANumber(_))
        ));
        assert!(matches!(
            parse_quantity("1 N^x"),
            Err(UnitError::Malformed(..))
        ));
    }

    #[test]
    fn dimensions_print_in_si() {
        assert_eq!(Dim::DAMPING.si_unit(), "N*s/m");
        assert_eq!(Dim([1, 3, -1]).si_unit(), "kg*m^3/s");
        assert_eq!(Dim([0, -1, -2]).si_unit(), "1/(m*s^2)");
        assert_eq!(Dim::FORCE.to_string(), "force [N]");
    }
}
