//! The one error type of the crate.
//!
//! Every fallible public function returns [`Result`]. The Python binding maps each variant onto
//! one exception class in exactly one place (`src/python/errors.rs`):
//!
//! | variant               | Python exception                                   |
//! |-----------------------|----------------------------------------------------|
//! | `InvalidParameter`    | `safegap.InvalidParameterError(SafegapError, ValueError)` |
//! | `Unstable`            | `safegap.UnstableError(SafegapError, ValueError)`  |
//! | `ModelFile`           | `safegap.ModelFileError(SafegapError)`             |
//! | `Numerical`           | `safegap.SafegapError`                             |

use std::fmt::Display;

/// Errors raised by the safegap core.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A caller-supplied parameter is NaN, infinite or outside its valid range. The message names
    /// the parameter, the value received and the valid range.
    #[error("{name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        /// The parameter's name as the public API spells it (e.g. `n_vehicles`).
        name: String,
        /// The value that was received, formatted.
        value: String,
        /// The valid range or set, in words (e.g. `an integer >= 2`).
        expected: String,
    },
    /// The offered load has no finite delay bound: the queue is unstable (utilisation >= 1) or no
    /// Chernoff parameter θ > 0 keeps the bound finite.
    #[error("unstable load: {detail}")]
    Unstable {
        /// Utilisation (offered load ÷ service capacity) where it is defined, else NaN.
        utilisation: f64,
        /// What was found, in words.
        detail: String,
    },
    /// A model file (surrogate or predictor) could not be loaded (missing, truncated, corrupt,
    /// or written by an incompatible format version) or saved (the path cannot be written).
    #[error("cannot {} model file {path}: {reason}", if *.saving { "save" } else { "load" })]
    ModelFile {
        /// The file's path, as given.
        path: String,
        /// Why it could not be used.
        reason: String,
        /// Whether the file was being saved (written) rather than loaded.
        saving: bool,
    },
    /// A numerical routine did not converge (a bracketing search left its range). This signals a
    /// bug or an extreme input rather than a caller mistake.
    #[error("numerical failure in {routine}: {detail}")]
    Numerical {
        /// The routine that failed.
        routine: &'static str,
        /// What happened.
        detail: String,
    },
}

/// Shorthand for `std::result::Result<T, safegap::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::InvalidParameter`] naming `name`, its `value` and the `expected` range.
    pub fn invalid(
        name: impl Into<String>,
        value: impl Display,
        expected: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// An [`Error::Unstable`] with the utilisation (NaN where undefined) and a description.
    pub fn unstable(utilisation: f64, detail: impl Into<String>) -> Self {
        Error::Unstable {
            utilisation,
            detail: detail.into(),
        }
    }

    /// An [`Error::ModelFile`] for a file at `path` that could not be loaded, with the `reason`.
    pub fn model_file(path: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::ModelFile {
            path: path.into(),
            reason: reason.into(),
            saving: false,
        }
    }

    /// An [`Error::ModelFile`] for a file at `path` that could not be saved, with the `reason`.
    pub fn model_file_save(path: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::ModelFile {
            path: path.into(),
            reason: reason.into(),
            saving: true,
        }
    }
}

/// Argument checks shared by every constructor. Each returns [`Error::InvalidParameter`] naming
/// the parameter and its valid range.
pub mod check {
    use super::{Error, Result};

    /// `value` is finite (not NaN, not ±∞).
    pub fn finite(name: &str, value: f64) -> Result<f64> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(Error::invalid(name, value, "a finite number"))
        }
    }

    /// `value` is finite and > 0.
    pub fn positive(name: &str, value: f64) -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(Error::invalid(name, value, "a finite number > 0"))
        }
    }

    /// `value` is finite and >= 0.
    pub fn non_negative(name: &str, value: f64) -> Result<f64> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(Error::invalid(name, value, "a finite number >= 0"))
        }
    }

    /// `lo <= value <= hi`.
    pub fn in_closed(name: &str, value: f64, lo: f64, hi: f64) -> Result<f64> {
        if value.is_finite() && (lo..=hi).contains(&value) {
            Ok(value)
        } else {
            Err(Error::invalid(
                name,
                value,
                format!("a number in [{lo}, {hi}]"),
            ))
        }
    }

    /// `lo < value < hi`.
    pub fn in_open(name: &str, value: f64, lo: f64, hi: f64) -> Result<f64> {
        if value.is_finite() && value > lo && value < hi {
            Ok(value)
        } else {
            Err(Error::invalid(
                name,
                value,
                format!("a number in ({lo}, {hi})"),
            ))
        }
    }

    /// A probability strictly inside (0, 1), e.g. a violation probability ε.
    pub fn open_probability(name: &str, value: f64) -> Result<f64> {
        in_open(name, value, 0.0, 1.0)
    }

    /// An integer `value >= min`.
    pub fn at_least(name: &str, value: usize, min: usize) -> Result<usize> {
        if value >= min {
            Ok(value)
        } else {
            Err(Error::invalid(name, value, format!("an integer >= {min}")))
        }
    }

    /// An integer in `lo..=hi`.
    pub fn int_in(name: &str, value: usize, lo: usize, hi: usize) -> Result<usize> {
        if (lo..=hi).contains(&value) {
            Ok(value)
        } else {
            Err(Error::invalid(
                name,
                value,
                format!("an integer in [{lo}, {hi}]"),
            ))
        }
    }

    /// The element of `all` whose name (`name_of`) is `s`: how a named option (a guard, a
    /// routing) is read from its name.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `name`, the string `s` quoted, and the valid names
    /// (`"a", "b" or "c"`).
    pub fn named<T: Copy>(
        name: &str,
        s: &str,
        all: &[T],
        name_of: impl Fn(T) -> &'static str,
    ) -> Result<T> {
        all.iter()
            .copied()
            .find(|&t| name_of(t) == s)
            .ok_or_else(|| {
                let names: Vec<String> = all.iter().map(|&t| format!("{:?}", name_of(t))).collect();
                let expected = match names.split_last() {
                    Some((last, [])) => last.clone(),
                    Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
                    None => "nothing (no valid names)".to_string(),
                };
                Error::invalid(name, format!("{s:?}"), expected)
            })
    }
}

/// `name()` and [`FromStr`](std::str::FromStr) for an enum of named choices, read through
/// [`check::named`] (the error names `$param` and lists the valid names):
///
/// ```text
/// named_choices!(Contention, "contention", { LoadAware => "load-aware", Saturated => "saturated" });
/// ```
#[macro_export]
macro_rules! named_choices {
    ($ty:ident, $param:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every choice, in declaration order.
            pub const CHOICES: &'static [$ty] = &[$($ty::$variant),+];

            /// The name the public API uses.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::str::FromStr for $ty {
            type Err = $crate::error::Error;
            fn from_str(s: &str) -> $crate::error::Result<Self> {
                $crate::error::check::named($param, s, $ty::CHOICES, $ty::name)
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_parameter_message_names_parameter_value_and_range() {
        let e = check::at_least("n_vehicles", 1, 2).unwrap_err();
        assert_eq!(
            e.to_string(),
            "n_vehicles = 1 is invalid: expected an integer >= 2"
        );
        let e = check::open_probability("epsilon", 1.5).unwrap_err();
        assert_eq!(
            e.to_string(),
            "epsilon = 1.5 is invalid: expected a number in (0, 1)"
        );
        assert!(check::positive("slot_s", f64::NAN).is_err());
        assert!(check::positive("slot_s", 0.0).is_err());
        assert_eq!(check::positive("slot_s", 1e-3), Ok(1e-3));
    }

    #[test]
    fn a_bad_name_lists_the_valid_ones() {
        let name_of = |i: usize| ["follower", "broadcast", "relay"][i];
        assert_eq!(check::named("routing", "relay", &[0, 1, 2], name_of), Ok(2));
        let e = check::named("routing", "bus", &[0, 1, 2], name_of).unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"routing = "bus" is invalid: expected "follower", "broadcast" or "relay""#
        );
        let e = check::named("routing", "bus", &[0], name_of).unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"routing = "bus" is invalid: expected "follower""#
        );
    }
}
