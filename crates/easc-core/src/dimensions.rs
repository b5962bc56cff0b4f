//! The degrees of freedom a front end can choose at run time.
//!
//! The components are generic over a `const N: usize` (one tick costs the same as hand-written
//! N-vector arithmetic). A front end that reads N from a file or a keyword picks one of the
//! instantiations listed in **one place**, [`easc_dimensions!`](crate::easc_dimensions) below;
//! everything else is generated from it:
//!
//! - [`SUPPORTED_DIMENSIONS`], [`MIN_DIMENSION`], [`MAX_DIMENSION`], [`check_dimension`];
//! - [`AnyScenario`], a scenario of any listed dimension, and
//!   [`with_scenario!`](crate::with_scenario) to run N-generic code on it;
//! - [`with_dimension!`](crate::with_dimension): a run-time `n` to a `const N` in scope;
//! - [`dimension_enum!`](crate::dimension_enum) and [`with_variant!`](crate::with_variant):
//!   the same kind of enum over any N-generic type (the Python classes use it).
//!
//! Adding a dimension is one entry in that list.
//!
//! ```
//! use easc_core::{with_dimension, SUPPORTED_DIMENSIONS};
//! fn zeros<const N: usize>() -> usize { [0.0f64; N].len() }
//! for &n in SUPPORTED_DIMENSIONS {
//!     assert_eq!(with_dimension!(n, N => zeros::<N>(), _ => 0), n);
//! }
//! assert_eq!(with_dimension!(SUPPORTED_DIMENSIONS.len() + 1, N => zeros::<N>(), _ => 0), 0);
//! ```

use crate::system::ScenarioConfig;

/// THE list of supported dimensions: `N Variant` pairs, in increasing order. It calls
/// `$crate::$callback! { ($args) 1 D1, 2 D2, ... }`; every dispatch is generated from it.
#[doc(hidden)]
#[macro_export]
macro_rules! easc_dimensions {
    ($callback:ident $args:tt) => {
        $crate::$callback! { $args 1 D1, 2 D2, 3 D3, 4 D4, 5 D5, 6 D6, 7 D7, 8 D8, 9 D9, 10 D10, 11 D11, 12 D12 }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __easc_list {
    (() $first:literal $fv:ident $(, $n:literal $v:ident)*) => {
        /// Every dimension (degrees of freedom) a front end can choose at run time, increasing.
        pub const SUPPORTED_DIMENSIONS: &[usize] = &[$first $(, $n)*];
        /// What a valid dimension is, for error messages.
        pub const EXPECTED: &str = concat!(
            "a supported number of degrees of freedom, one of [",
            stringify!($first) $(, ", ", stringify!($n))*,
            "]"
        );
    };
}
easc_dimensions!(__easc_list());

/// The smallest supported dimension.
pub const MIN_DIMENSION: usize = SUPPORTED_DIMENSIONS[0];
/// The largest supported dimension.
pub const MAX_DIMENSION: usize = SUPPORTED_DIMENSIONS[SUPPORTED_DIMENSIONS.len() - 1];

/// Whether `n` is a supported dimension.
pub fn is_supported(n: usize) -> bool {
    SUPPORTED_DIMENSIONS.contains(&n)
}

/// The supported dimensions in words: `"1 to 12"` (a contiguous list) or `"1, 2, 3 or 6"`.
pub fn supported_text() -> String {
    let s = SUPPORTED_DIMENSIONS;
    if s.windows(2).all(|w| w[1] == w[0] + 1) {
        return format!("{MIN_DIMENSION} to {MAX_DIMENSION}");
    }
    let head: Vec<String> = s[..s.len() - 1].iter().map(|n| n.to_string()).collect();
    match head.is_empty() {
        true => MAX_DIMENSION.to_string(),
        false => format!("{} or {MAX_DIMENSION}", head.join(", ")),
    }
}

/// `Ok(n)` for a supported dimension, else [`unsupported_dimension`].
pub fn check_dimension(what: &str, n: usize) -> crate::Result<usize> {
    match is_supported(n) {
        true => Ok(n),
        false => Err(unsupported_dimension(what, n)),
    }
}

/// [`Error::InvalidParameter`](crate::Error) naming `what` (the parameter or file location),
/// the dimension `n` and the supported ones ([`EXPECTED`]).
pub fn unsupported_dimension(what: &str, n: usize) -> crate::Error {
    crate::Error::InvalidParameter {
        name: what.to_string(),
        value: n.to_string(),
        expected: EXPECTED,
        param: None,
    }
}

/// One variant of an enum made by [`dimension_enum!`](crate::dimension_enum): the `N`-DOF
/// value. Generic code bounded by `E: Variant<N>` can wrap and unwrap without naming the
/// variant.
pub trait Variant<const N: usize>: Sized {
    /// The `N`-DOF payload.
    type Inner;
    /// Wrap an `N`-DOF value.
    fn wrap(inner: Self::Inner) -> Self;
    /// The payload, if this is the `N`-DOF variant.
    fn get(&self) -> Option<&Self::Inner>;
    /// The payload, mutably, if this is the `N`-DOF variant.
    fn get_mut(&mut self) -> Option<&mut Self::Inner>;
}

/// An enum with one variant `D<N>(Alias<N>)` per supported dimension, for any type alias
/// generic over `const N: usize`; with `dimension()`, `From<Alias<N>>` and
/// [`Variant<N>`](crate::dimensions::Variant). Use [`with_variant!`](crate::with_variant) to
/// run N-generic code on it.
///
/// ```
/// type Vector<const N: usize> = [f64; N];
/// easc_core::dimension_enum! {
///     /// A vector of any supported length.
///     #[derive(Debug, Clone, PartialEq)]
///     pub enum AnyVector = Vector;
/// }
/// let v = AnyVector::from([1.0, 2.0, 3.0]);
/// assert_eq!(v.dimension(), 3);
/// assert_eq!(easc_core::with_variant!(AnyVector, &v, x => x.iter().sum::<f64>()), 6.0);
/// ```
#[macro_export]
macro_rules! dimension_enum {
    ($(#[$attr:meta])* $vis:vis enum $name:ident = $alias:ident;) => {
        $crate::easc_dimensions!(__easc_enum ($(#[$attr])* $vis $name $alias));
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __easc_enum {
    (($(#[$attr:meta])* $vis:vis $name:ident $alias:ident) $($n:literal $v:ident),*) => {
        $(#[$attr])*
        #[allow(clippy::large_enum_variant)] // chosen once per run, never on a hot path
        $vis enum $name {
            $(
                #[doc = concat!(stringify!($n), " DOF.")]
                $v($alias<$n>),
            )*
        }
        impl $name {
            /// Degrees of freedom.
            #[allow(dead_code)]
            pub fn dimension(&self) -> usize {
                match self {
                    $($name::$v(_) => $n,)*
                }
            }
        }
        $(
            impl ::core::convert::From<$alias<$n>> for $name {
                fn from(inner: $alias<$n>) -> Self {
                    $name::$v(inner)
                }
            }
            impl $crate::dimensions::Variant<$n> for $name {
                type Inner = $alias<$n>;
                fn wrap(inner: $alias<$n>) -> Self {
                    $name::$v(inner)
                }
                #[allow(unreachable_patterns)]
                fn get(&self) -> Option<&$alias<$n>> {
                    match self {
                        $name::$v(x) => Some(x),
                        _ => None,
                    }
                }
                #[allow(unreachable_patterns)]
                fn get_mut(&mut self) -> Option<&mut $alias<$n>> {
                    match self {
                        $name::$v(x) => Some(x),
                        _ => None,
                    }
                }
            }
        )*
    };
}

/// Run an expression generic over `N` on an enum made by
/// [`dimension_enum!`](crate::dimension_enum) (named by an identifier in scope):
/// `with_variant!(AnyPid, &mut pid, p => p.reset())`. `$v` binds the payload.
#[macro_export]
macro_rules! with_variant {
    ($name:ident, $e:expr, $v:pat => $body:expr) => {
        $crate::easc_dimensions!(__easc_variant_arms($name, $e, $v, $body))
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __easc_variant_arms {
    (($name:ident, $e:expr, $x:pat, $body:expr) $($n:literal $v:ident),*) => {
        match $e {
            $($name::$v($x) => $body,)*
        }
    };
}

/// A run-time dimension `n` to a `const N: usize` in scope of `body`; `other` runs for an
/// unsupported `n`: `with_dimension!(n, N => build::<N>(), _ => Err(..))`.
#[macro_export]
macro_rules! with_dimension {
    ($n:expr, $N:ident => $body:expr, _ => $other:expr) => {
        $crate::easc_dimensions!(__easc_dimension_arms($n, $N, $body, $other))
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __easc_dimension_arms {
    (($e:expr, $N:ident, $body:expr, $other:expr) $($n:literal $v:ident),*) => {
        match $e {
            $($n => {
                #[allow(non_upper_case_globals)]
                const $N: usize = $n;
                $body
            })*
            _ => $other,
        }
    };
}

/// A 1-DOF scenario broadcast to `N` identical, decoupled degrees of freedom (every per-DOF
/// value copied to each axis).
pub fn lift<const N: usize>(c: &ScenarioConfig<1>) -> ScenarioConfig<N> {
    ScenarioConfig::broadcast(c)
}

type Scenario<const N: usize> = ScenarioConfig<N>;
dimension_enum! {
    /// A scenario of any supported dimension ([`SUPPORTED_DIMENSIONS`]), for front ends that
    /// read the dimension from a file. Use [`with_scenario!`](crate::with_scenario) to run
    /// generic code on it.
    #[derive(Debug, Clone, PartialEq)]
    pub enum AnyScenario = Scenario;
}

impl AnyScenario {
    /// Scenario name.
    pub fn name(&self) -> &str {
        crate::with_scenario!(self, c => &c.name)
    }
}

/// Run an expression generic over `N` on an [`AnyScenario`]:
/// `with_scenario!(any, cfg => simulate(cfg))`.
#[macro_export]
macro_rules! with_scenario {
    ($any:expr, $cfg:pat => $body:expr) => {
        $crate::easc_dimensions!(__easc_scenario_arms($any, $cfg, $body))
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __easc_scenario_arms {
    (($e:expr, $x:pat, $body:expr) $($n:literal $v:ident),*) => {
        match $e {
            $($crate::AnyScenario::$v($x) => $body,)*
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{simulate, PaperScenario};

    #[test]
    fn the_list_is_every_n_from_1_to_12() {
        assert_eq!(
            SUPPORTED_DIMENSIONS,
            (1..=12).collect::<Vec<_>>().as_slice()
        );
        assert_eq!((MIN_DIMENSION, MAX_DIMENSION), (1, 12));
        assert_eq!(supported_text(), "1 to 12");
        assert!(!is_supported(0) && !is_supported(13) && is_supported(7));
    }

    #[test]
    fn with_dimension_gives_the_const_of_the_value() {
        for n in 0..=20usize {
            let got = with_dimension!(n, N => Some([0u8; N].len()), _ => None);
            assert_eq!(got, is_supported(n).then_some(n), "n = {n}");
        }
    }

    #[test]
    fn enum_variants_carry_their_dimension() {
        let base = ScenarioConfig::paper(PaperScenario::Ideal);
        for &n in SUPPORTED_DIMENSIONS {
            let any =
                with_dimension!(n, N => AnyScenario::from(lift::<N>(&base)), _ => unreachable!());
            assert_eq!(any.dimension(), n);
            assert_eq!(
                with_scenario!(&any, c => c.easc.setpoint_computing.start.len()),
                n
            );
            assert_eq!(any.name(), "ideal");
        }
        let a = AnyScenario::from(lift::<7>(&base));
        assert!(<AnyScenario as Variant<7>>::get(&a).is_some());
        assert!(<AnyScenario as Variant<6>>::get(&a).is_none());
    }

    #[test]
    fn unsupported_dimension_names_value_and_range() {
        let e = check_dimension("dof", 13).unwrap_err();
        let s = e.to_string();
        assert_eq!(
            s,
            "invalid parameter `dof` = 13: expected a supported number \
             of degrees of freedom, one of [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]"
        );
        assert_eq!(check_dimension("dof", 12).unwrap(), 12);
    }

    #[test]
    fn every_dimension_runs_the_paper_cart_on_each_axis() {
        // N identical decoupled axes: each axis's trace equals the 1-DOF run, and the
        // scalar energies are N times the 1-DOF ones.
        let base = ScenarioConfig::paper(PaperScenario::Friction);
        let (one, _) = simulate(&base).unwrap();
        for &n in SUPPORTED_DIMENSIONS {
            with_dimension!(n, N => {
                let (tr, _) = simulate(&lift::<N>(&base)).unwrap();
                assert_eq!(tr.len(), one.len());
                for (r, o) in tr.iter().zip(&one) {
                    for j in 0..N {
                        assert_eq!(r.x[j].to_bits(), o.x[0].to_bits(), "N = {N}, axis {j}");
                        assert_eq!(r.f[j].to_bits(), o.f[0].to_bits(), "N = {N}, axis {j}");
                    }
                    let tol = 1e-12 * (1.0 + o.e_kin.abs()) * N as f64;
                    assert!((r.e_kin - N as f64 * o.e_kin).abs() <= tol, "N = {N}");
                }
            }, _ => unreachable!());
        }
    }
}
