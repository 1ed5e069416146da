//! The onboard estimators of sec. IV, and what their two filter types share: 3-vector blocks of
//! the state, block-diagonal covariances, and the checks of configs and samples.

pub mod payload;
pub mod uav_force;

use nalgebra::{SMatrix, SVector, Vector3};
use tandemlift_env::measurements::Sample;
use uav_force::EstimatorError;

/// The 3-vector at state rows `i..i + 3`.
pub(crate) fn seg<const N: usize>(x: &SVector<f64, N>, i: usize) -> Vector3<f64> {
    Vector3::new(x[i], x[i + 1], x[i + 2])
}

/// Writes `v` into state rows `i..i + 3`.
pub(crate) fn set_seg<const N: usize>(x: &mut SVector<f64, N>, i: usize, v: &Vector3<f64>) {
    x[i] = v.x;
    x[i + 1] = v.y;
    x[i + 2] = v.z;
}

/// The diagonal matrix whose 3-row blocks starting at each `(row, value)` hold `value`; other
/// entries are zero.
pub(crate) fn block_diagonal<const N: usize>(blocks: &[(usize, f64)]) -> SMatrix<f64, N, N> {
    let mut d = SVector::<f64, N>::zeros();
    for &(row, value) in blocks {
        d.fixed_rows_mut::<3>(row).fill(value);
    }
    SMatrix::from_diagonal(&d)
}

/// Every named config field finite and positive, the first failure as
/// `EstimatorError::InvalidConfig`.
pub(crate) fn check_all_positive(fields: &[(&'static str, f64)]) -> Result<(), EstimatorError> {
    fields
        .iter()
        .try_for_each(|&(field, value)| uav_force::check_positive(field, value))
}

/// A present vector sample must be finite; `what` names it in the error.
pub(crate) fn check_vector_sample(
    sample: &Option<Sample<Vector3<f64>>>,
    what: &'static str,
) -> Result<(), EstimatorError> {
    match sample {
        Some(s) if !uav_force::finite3(&s.value) => Err(EstimatorError::InvalidInput(what)),
        _ => Ok(()),
    }
}
