//! Conversions shared by every wrapper: scalar-or-array arguments and numpy results.

use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::prelude::*;

use crate::error::check;
use crate::network::DelayModel;
use crate::Result;

/// Applies `f` to a float, or elementwise to a numpy array (any shape), returning a float or an
/// array of the same shape. The GIL is released while an array is processed.
pub fn map_scalar_or_array<'py>(
    py: Python<'py>,
    value: &Bound<'py, PyAny>,
    f: impl Fn(f64) -> Result<f64> + Send + Sync,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(x) = value.extract::<f64>() {
        return Ok(f(x)?.into_pyobject(py)?.into_any());
    }
    let array: PyReadonlyArrayDyn<'py, f64> = value.extract()?;
    let input = array.as_array().to_owned();
    let output = py.detach(|| -> Result<_> {
        let mut out = input;
        for v in out.iter_mut() {
            *v = f(*v)?;
        }
        Ok(out)
    })?;
    let result: Bound<'py, PyArrayDyn<f64>> = output.into_pyarray(py);
    Ok(result.into_any())
}

/// `violation_probability(delay_s)` of a delay-model class: ε(d) ≥ P(D > d) of `model` for a
/// delay in seconds (float or numpy array, as [`map_scalar_or_array`]).
pub fn violation_probability<'py>(
    py: Python<'py>,
    model: &dyn DelayModel,
    delay_s: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    map_scalar_or_array(py, delay_s, |d| model.violation_probability(d))
}

/// `delay_bound(epsilon)` of a delay-model class, without the GIL: the smallest delay (s) whose
/// violation probability is at most `epsilon` ([`DelayModel::delay_bound`]).
pub fn delay_bound(py: Python<'_>, model: &dyn DelayModel, epsilon: f64) -> PyResult<f64> {
    Ok(py.detach(|| model.delay_bound(epsilon))?)
}

/// `mean_delay_bound_s` of a delay-model class, without the GIL
/// ([`DelayModel::mean_delay_bound_s`]).
pub fn mean_delay_bound_s(py: Python<'_>, model: &dyn DelayModel) -> PyResult<f64> {
    Ok(py.detach(|| model.mean_delay_bound_s())?)
}

/// `simulate(slots=, seed=)` of a slotted delay-model class: `simulate(slots, seed)` without
/// the GIL, `slots` a count and `seed` a seed (0 when omitted), the delays as a numpy array.
pub fn simulate_slots<'py>(
    py: Python<'py>,
    slots: &Bound<'py, PyAny>,
    seed: Option<&Bound<'py, PyAny>>,
    simulate: impl FnOnce(u64, u64) -> Result<Vec<f64>> + Send,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let slots = count("slots", slots, "an integer in [1, 4294967296]")? as u64;
    let seed = seed.map(self::seed).transpose()?.unwrap_or(0);
    let sample = py.detach(|| simulate(slots, seed))?;
    Ok(sample.into_pyarray(py))
}

/// A float sequence from a 1-D numpy float array (fast path) or any sequence of numbers.
pub fn f64_vec(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        return Ok(array.as_array().to_vec());
    }
    value.extract::<Vec<f64>>()
}

/// A Python integer argument as `T` in `[lo, hi]`, or [`crate::Error::InvalidParameter`] naming
/// `name`, the value received and the range. Every way to miss — a negative count, an integer
/// too large for `T` (even for 128 bits), a float or another type — gets that one error, never
/// an `OverflowError` or a `TypeError`.
pub fn int_in<T>(name: &str, value: &Bound<'_, PyAny>, lo: T, hi: T) -> crate::Result<T>
where
    T: TryFrom<i128> + PartialOrd + Copy + std::fmt::Display,
{
    value
        .extract::<i128>()
        .ok()
        .and_then(|v| T::try_from(v).ok())
        .filter(|v| *v >= lo && *v <= hi)
        .ok_or_else(|| {
            crate::Error::invalid(name, repr(value), format!("an integer in [{lo}, {hi}]"))
        })
}

/// A Python integer as a count (`usize`), or [`crate::Error::InvalidParameter`] naming it with
/// the `expected` range in words (see [`int_in`] for what is caught).
pub fn count(name: &str, value: &Bound<'_, PyAny>, expected: &str) -> crate::Result<usize> {
    int_in(name, value, 0, usize::MAX)
        .map_err(|_| crate::Error::invalid(name, repr(value), expected))
}

/// A Python integer as a `usize` checked by a core range check `check(name, v)` (e.g.
/// [`in_range`], [`at_least`], or a core function that validates `v`; it must be a pure check,
/// as it is called on 0 and `usize::MAX`). Every way to miss gets that check's message, so a
/// negative value reads like any other value out of range:
///
/// - a negative integer, or not an integer at all (a float, another type), gets the message
///   the check gives 0, or, where 0 is valid, the one it gives `usize::MAX`;
/// - an integer beyond `usize` gets the message the check gives `usize::MAX`;
///
/// each with the value received (its `repr`). A check that fails on another parameter for that
/// stand-in value returns its error as is; one that accepts it leaves "an integer in
/// [0, 2⁶⁴−1]" (or "<= 2⁶⁴−1") as the range.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] as above, or what `check` returns.
pub fn to_usize<T>(
    name: &str,
    value: &Bound<'_, PyAny>,
    check: impl Fn(&str, usize) -> crate::Result<T>,
) -> crate::Result<T> {
    let int = value.extract::<i128>().ok();
    if let Some(v) = int.and_then(|v| usize::try_from(v).ok()) {
        return check(name, v);
    }
    let too_large = int.is_some_and(|v| v > 0);
    let stand_ins: &[usize] = if too_large {
        &[usize::MAX]
    } else {
        &[0, usize::MAX]
    };
    for &v in stand_ins {
        match check(name, v) {
            Ok(_) => {}
            Err(crate::Error::InvalidParameter {
                name: n, expected, ..
            }) if n == name => return Err(crate::Error::invalid(name, repr(value), expected)),
            Err(other) => return Err(other),
        }
    }
    let expected = if too_large {
        format!("an integer <= {}", usize::MAX)
    } else {
        format!("an integer in [0, {}]", usize::MAX)
    };
    Err(crate::Error::invalid(name, repr(value), expected))
}

/// The check of [`to_usize`] for an integer in `[lo, hi]` ([`check::int_in`]).
pub fn in_range((lo, hi): (usize, usize)) -> impl Fn(&str, usize) -> crate::Result<usize> {
    move |name, v| check::int_in(name, v, lo, hi)
}

/// The check of [`to_usize`] for an integer `>= min` ([`check::at_least`]).
pub fn at_least(min: usize) -> impl Fn(&str, usize) -> crate::Result<usize> {
    move |name, v| check::at_least(name, v, min)
}

/// A list of Python integers as `usize`s, each checked as [`to_usize`] does.
///
/// # Errors
/// A `TypeError` unless `value` is a sequence; else as [`to_usize`] for the first bad item.
pub fn usize_vec(
    name: &str,
    value: &Bound<'_, PyAny>,
    check: impl Fn(&str, usize) -> crate::Result<usize>,
) -> PyResult<Vec<usize>> {
    let items: Vec<Bound<'_, PyAny>> = value.extract()?;
    Ok(items
        .iter()
        .map(|v| to_usize(name, v, &check))
        .collect::<crate::Result<_>>()?)
}

/// A seed: any integer in [0, 2**64 − 1] (see [`int_in`]).
pub fn seed(value: &Bound<'_, PyAny>) -> crate::Result<u64> {
    int_in("seed", value, 0, u64::MAX)
}

/// A Python integer as `i64` for a core check that names its own range (`check(name, v)`); a
/// value beyond `i64` gets that check's message for `i64::MAX` with the value received.
pub fn checked_i64<T>(
    name: &str,
    value: &Bound<'_, PyAny>,
    check: impl Fn(&str, i64) -> crate::Result<T>,
) -> crate::Result<T> {
    match value
        .extract::<i128>()
        .ok()
        .and_then(|v| i64::try_from(v).ok())
    {
        Some(v) => check(name, v),
        None => match check(name, i64::MAX) {
            Err(crate::Error::InvalidParameter { name, expected, .. }) => {
                Err(crate::Error::invalid(name, repr(value), expected))
            }
            _ => Err(crate::Error::invalid(
                name,
                repr(value),
                "an integer in range",
            )),
        },
    }
}

/// `repr(value)`, for error messages.
pub fn repr(value: &Bound<'_, PyAny>) -> String {
    value.repr().map(|r| r.to_string()).unwrap_or_default()
}

/// A JSON value as the equivalent Python object (dict, list, str, float, int, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?
        .call_method1("loads", (value.to_string(),))
}

/// A Python object (dict, list, …) as a JSON value, through the `json` module.
pub fn py_to_json(value: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let text: String = value
        .py()
        .import("json")?
        .call_method1("dumps", (value,))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| {
        crate::Error::invalid("params", e.to_string(), "a JSON-serialisable mapping").into()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    /// `to_usize` of the Python integer `source` (evaluated) under `check`: the error's value
    /// and range, or "ok".
    fn outcome(source: &str, check: impl Fn(&str, usize) -> crate::Result<usize>) -> String {
        Python::initialize();
        Python::attach(|py| {
            let code = std::ffi::CString::new(source).unwrap();
            let value = py.eval(&code, None, None).unwrap();
            match to_usize("n", &value, check) {
                Ok(v) => format!("ok {v}"),
                Err(Error::InvalidParameter {
                    name,
                    value,
                    expected,
                }) => {
                    assert_eq!(name, "n");
                    format!("{value}: {expected}")
                }
                Err(other) => panic!("{other:?}"),
            }
        })
    }

    #[test]
    fn a_negative_count_gets_the_range_of_any_bad_count() {
        // n_steps = -1 and 0 read alike (the range is [1, 10⁸], not that of u64).
        let steps = || in_range(crate::trace::N_STEPS_RANGE);
        assert_eq!(outcome("0", steps()), "0: an integer in [1, 100000000]");
        assert_eq!(outcome("-1", steps()), "-1: an integer in [1, 100000000]");
        assert_eq!(
            outcome("2**70", steps()),
            "1180591620717411303424: an integer in [1, 100000000]"
        );
        assert_eq!(outcome("1.5", steps()), "1.5: an integer in [1, 100000000]");
        assert_eq!(outcome("7", steps()), "ok 7");
        // A range that includes 0 (a level) takes its upper end from the check.
        let level = || in_range((0, 7));
        assert_eq!(outcome("-1", level()), "-1: an integer in [0, 7]");
        assert_eq!(outcome("8", level()), "8: an integer in [0, 7]");
        // An open range (epochs >= 1).
        assert_eq!(outcome("-3", at_least(1)), "-3: an integer >= 1");
        assert_eq!(
            outcome("2**70", at_least(1)),
            "1180591620717411303424: an integer <= 18446744073709551615"
        );
        // hops: the caller's range names n_vehicles − 1 as a number.
        assert_eq!(outcome("-1", in_range((1, 9))), "-1: an integer in [1, 9]");
        assert_eq!(outcome("10", in_range((1, 9))), "10: an integer in [1, 9]");
    }

    #[test]
    fn a_check_on_another_parameter_is_returned_as_is() {
        Python::initialize();
        Python::attach(|py| {
            let minus_one = (-1i64).into_pyobject(py).unwrap().into_any();
            let bad_snr = to_usize("n_vehicles", &minus_one, |_, n| {
                crate::network::Conditions::new(f64::NAN, 1.0, n)
            });
            assert!(
                matches!(&bad_snr, Err(Error::InvalidParameter { name, .. }) if name == "snr_db"),
                "{bad_snr:?}"
            );
            let bad_n = to_usize("n_vehicles", &minus_one, |_, n| {
                crate::network::Conditions::new(20.0, 1.0, n)
            });
            assert_eq!(
                bad_n.unwrap_err().to_string(),
                "n_vehicles = -1 is invalid: expected an integer >= 1"
            );
        });
    }
}
