//! Enumerations that parse and print their own model-language names, one table per type.
//!
//! [`named_enum!`](crate::named_enum) gives a field-less enum `NAMES` (in variant order),
//! `ALL`, `name()`, `parse()`, [`Display`](core::fmt::Display) and
//! [`FromStr`](core::str::FromStr) (whose error, [`UnknownName`], lists the valid names). The
//! model checker, the CLI and the Python bindings use these instead of matching strings.

use core::fmt;

/// A name that is none of an enumeration's names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownName {
    /// The name given.
    pub given: String,
    /// What it should have been (e.g. `profile`).
    pub what: &'static str,
    /// The valid names.
    pub expected: &'static [&'static str],
}

impl UnknownName {
    /// The valid names as `"a", "b" or "c"`.
    pub fn choices(&self) -> String {
        quoted_choices(self.expected)
    }
}

/// `names` as `"a", "b" or "c"`.
pub fn quoted_choices(names: &[&str]) -> String {
    let q: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    match q.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "`{}` is not a {}: expected {}",
            self.given,
            self.what,
            self.choices()
        )
    }
}

impl std::error::Error for UnknownName {}

/// Give a field-less enum its model-language names:
///
/// ```
/// #[derive(Debug, Clone, Copy, PartialEq)]
/// enum Shape { Round, Square }
/// easc_core::named_enum!(Shape, "shape", { Round => "round", Square => "square" });
/// assert_eq!(Shape::NAMES, ["round", "square"]);
/// assert_eq!("square".parse::<Shape>(), Ok(Shape::Square));
/// assert_eq!(Shape::Round.to_string(), "round");
/// assert_eq!(
///     "oval".parse::<Shape>().unwrap_err().to_string(),
///     "`oval` is not a shape: expected \"round\" or \"square\""
/// );
/// ```
#[macro_export]
macro_rules! named_enum {
    ($ty:ty, $what:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Names in model files, on the command line and in Python, in variant order.
            pub const NAMES: &'static [&'static str] = &[$($name),+];
            /// Every variant, in the order of [`NAMES`](Self::NAMES).
            pub const ALL: &'static [Self] = &[$(<$ty>::$variant),+];
            /// The name of this variant.
            pub const fn name(self) -> &'static str {
                match self {
                    $(<$ty>::$variant => $name),+
                }
            }
            /// The variant called `s`.
            pub fn parse(s: &str) -> Option<Self> {
                match s {
                    $($name => Some(<$ty>::$variant),)+
                    _ => None,
                }
            }
        }
        impl ::core::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                f.write_str(self.name())
            }
        }
        impl ::core::str::FromStr for $ty {
            type Err = $crate::names::UnknownName;
            fn from_str(s: &str) -> ::core::result::Result<Self, Self::Err> {
                <$ty>::parse(s).ok_or_else(|| $crate::names::UnknownName {
                    given: s.to_string(),
                    what: $what,
                    expected: <$ty>::NAMES,
                })
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use crate::plant::Integrator;
    use crate::sequence::{AdaptationKind, BudgetSource, Profile};
    use crate::PaperScenario;

    fn round_trips<T>(all: &[T], names: &[&str])
    where
        T: Copy + PartialEq + core::fmt::Debug + core::fmt::Display + core::str::FromStr,
        <T as core::str::FromStr>::Err: core::fmt::Debug,
    {
        assert_eq!(all.len(), names.len());
        for (v, n) in all.iter().zip(names) {
            assert_eq!(v.to_string(), *n);
            assert_eq!(n.parse::<T>().unwrap(), *v);
        }
        assert!("no such name".parse::<T>().is_err());
    }

    #[test]
    fn every_config_enum_round_trips_its_names() {
        round_trips(Profile::ALL, &["linear", "minimum_jerk"]);
        round_trips(BudgetSource::ALL, &["lockstep", "preview"]);
        round_trips(Integrator::ALL, &["exact_zoh", "semi_implicit_euler"]);
        round_trips(AdaptationKind::ALL, &["none", "tank_servo", "guaranteed"]);
        round_trips(PaperScenario::ALL, &["ideal", "friction", "adapted"]);
        let e = "cubic".parse::<Profile>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "`cubic` is not a profile: expected \"linear\" or \"minimum_jerk\""
        );
    }
}
