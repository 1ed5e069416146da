//! Range checks on configuration numbers, shared by the parameter errors of the controllers, the
//! curvature fit and the planners.

/// An error with an `InvalidParameter { name, value, reason }` variant, implemented beside each
/// such error type. The checks name the first `(name, value)` pair that fails, with the reason
/// the messages have always given.
pub(crate) trait InvalidParameter: Sized {
    /// The `InvalidParameter` variant.
    fn invalid(name: &'static str, value: f64, reason: &'static str) -> Self;

    /// Every value finite and > 0.
    fn positive(params: &[(&'static str, f64)]) -> Result<(), Self> {
        first_failing(params, |v| v > 0.0, "must be finite and > 0")
    }

    /// Every value finite and >= 0.
    fn non_negative(params: &[(&'static str, f64)]) -> Result<(), Self> {
        first_failing(params, |v| v >= 0.0, "must be finite and >= 0")
    }
}

/// `&[(name, value)]` of fields of `$s`, each named as its field: `fields!(self, k1, k2)` is
/// `&[("k1", self.k1), ("k2", self.k2)]`.
macro_rules! fields {
    ($s:ident, $($field:ident),+ $(,)?) => {
        &[$((stringify!($field), $s.$field)),+]
    };
}
pub(crate) use fields;

fn first_failing<E: InvalidParameter>(
    params: &[(&'static str, f64)],
    ok: fn(f64) -> bool,
    reason: &'static str,
) -> Result<(), E> {
    match params.iter().find(|(_, v)| !(v.is_finite() && ok(*v))) {
        Some(&(name, value)) => Err(E::invalid(name, value, reason)),
        None => Ok(()),
    }
}
