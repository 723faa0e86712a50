//! The checks every section shares: finite, positive, non-negative numbers and sorted tables.

use crate::interp::Table1;

/// A value that fails validation: the key (dotted path) and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub key: String,
    pub message: String,
}

pub(crate) fn invalid(key: impl Into<String>, message: impl Into<String>) -> Invalid {
    Invalid {
        key: key.into(),
        message: message.into(),
    }
}

pub(crate) fn finite(key: &str, v: f64) -> Result<f64, Invalid> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be a finite number, got {v}")))
    }
}

pub(crate) fn positive(key: &str, v: f64) -> Result<f64, Invalid> {
    if finite(key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be positive, got {v}")))
    }
}

pub(crate) fn non_negative(key: &str, v: f64) -> Result<f64, Invalid> {
    if finite(key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must not be negative, got {v}")))
    }
}

pub(crate) fn table(key_x: &str, key_y: &str, x: &[f64], y: &[f64]) -> Result<Table1, Invalid> {
    for (i, v) in x.iter().enumerate() {
        finite(&format!("{key_x}[{i}]"), *v)?;
    }
    for (i, v) in y.iter().enumerate() {
        finite(&format!("{key_y}[{i}]"), *v)?;
    }
    // The axis first: an empty or unsorted one is wrong whatever the values' length.
    crate::interp::check_breakpoints("x", x).map_err(|e| match e {
        crate::interp::TableError::NotIncreasing { index, .. } => invalid(
            format!("{key_x}[{index}]"),
            format!(
                "must be strictly increasing: element [{index}] is not greater than element [{}]",
                index - 1
            ),
        ),
        crate::interp::TableError::Empty { .. } => {
            invalid(key_x, "must not be empty: a table needs at least one point")
        }
        e => invalid(key_x, e.to_string()),
    })?;
    if x.len() != y.len() {
        return Err(invalid(
            key_y,
            format!(
                "has {} values but `{key_x}` has {} (tables must not be ragged)",
                y.len(),
                x.len()
            ),
        ));
    }
    Table1::new(x.to_vec(), y.to_vec()).map_err(|e| invalid(key_x, e.to_string()))
}
