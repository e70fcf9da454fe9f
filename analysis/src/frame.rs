//! Snapshot -> polars, without copying the particle columns.
//!
//! polars 0.55 uses its own Arrow implementation (polars-arrow), so arrays move
//! across through the Arrow C Data Interface: arrow-rs exports each column as
//! an `FFI_ArrowArray`/`FFI_ArrowSchema` pair, polars-arrow imports the same
//! C structs. Only pointers and the release callback cross; the value buffers
//! are shared (tested below by comparing buffer addresses).

use arrow_array::Array;
use arrow_array::ffi::{FFI_ArrowArray, FFI_ArrowSchema, to_ffi};
use polars::prelude::*;

use crate::error::{Error, Result};
use crate::snapshot::Snapshot;

// The two crates define the same `#[repr(C)]` structs of the C Data Interface;
// the transmutes below rely on their sizes being equal.
const _: () = assert!(
    std::mem::size_of::<FFI_ArrowArray>() == std::mem::size_of::<polars_arrow::ffi::ArrowArray>()
);
const _: () = assert!(
    std::mem::size_of::<FFI_ArrowSchema>() == std::mem::size_of::<polars_arrow::ffi::ArrowSchema>()
);

/// Moves one arrow-rs array into a polars series sharing its buffers.
fn series_from_arrow(name: &str, array: &dyn Array) -> Result<Series> {
    let (ffi_array, ffi_schema) =
        to_ffi(&array.to_data()).map_err(|e| Error::Invalid(e.to_string()))?;
    // SAFETY: both types are the C Data Interface's `ArrowArray` and
    // `ArrowSchema` structs (`#[repr(C)]`, sizes asserted above); ownership of
    // the release callbacks passes to polars-arrow, which calls them once.
    let (pl_array, pl_schema): (
        polars_arrow::ffi::ArrowArray,
        polars_arrow::ffi::ArrowSchema,
    ) = unsafe {
        (
            std::mem::transmute::<FFI_ArrowArray, polars_arrow::ffi::ArrowArray>(ffi_array),
            std::mem::transmute::<FFI_ArrowSchema, polars_arrow::ffi::ArrowSchema>(ffi_schema),
        )
    };
    // SAFETY: the structs were produced by arrow-rs's exporter just above and
    // are valid by the C Data Interface's contract.
    let field = unsafe { polars_arrow::ffi::import_field_from_c(&pl_schema) }?;
    let arr = unsafe { polars_arrow::ffi::import_array_from_c(pl_array, field.dtype().clone()) }?;
    Ok(Series::from_arrow(name.into(), arr)?)
}

/// The particle table as a polars `DataFrame` sharing the snapshot's buffers.
pub fn to_dataframe(snap: &Snapshot) -> Result<DataFrame> {
    let batch = snap.batch();
    let schema = batch.schema();
    let cols = schema
        .fields()
        .iter()
        .zip(batch.columns())
        .map(|(f, a)| series_from_arrow(f.name(), a.as_ref()).map(Column::from))
        .collect::<Result<Vec<_>>>()?;
    Ok(DataFrame::new(snap.len(), cols)?)
}

/// The particle table as a `LazyFrame` (no copy; nothing is computed until
/// a query collects).
pub fn to_lazy(snap: &Snapshot) -> Result<LazyFrame> {
    Ok(to_dataframe(snap)?.lazy())
}

/// Adds cylindrical columns about `centre`: `R` = sqrt(x^2 + y^2), `theta` =
/// atan2(y, x), `zc` = z - z_centre, and, when velocities are present,
/// `vR` = (x vx + y vy)/R and `vtheta` = (x vy - y vx)/R (DESIGN conventions),
/// with x, y relative to the centre.
pub fn with_cylindrical(lf: LazyFrame, centre: [f64; 3], has_velocity: bool) -> LazyFrame {
    let dx = col("x") - lit(centre[0]);
    let dy = col("y") - lit(centre[1]);
    let r = (dx.clone() * dx.clone() + dy.clone() * dy.clone()).sqrt();
    let mut exprs = vec![
        r.clone().alias("R"),
        dy.clone().arctan2(dx.clone()).alias("theta"),
        (col("z") - lit(centre[2])).alias("zc"),
    ];
    if has_velocity {
        exprs.push(((dx.clone() * col("vx") + dy.clone() * col("vy")) / r.clone()).alias("vR"));
        exprs.push(((dx * col("vy") - dy * col("vx")) / r).alias("vtheta"));
    }
    lf.with_columns(exprs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Columns, Meta};

    fn snap() -> Snapshot {
        Snapshot::from_columns(
            Columns {
                id: Some(vec![1, 2]),
                x: vec![3.0, 0.0],
                y: vec![4.0, -2.0],
                z: vec![0.5, -0.5],
                v: Some([vec![-4.0, 1.0], vec![3.0, 0.0], vec![0.0, 0.0]]),
                m: vec![1.0, 1.0],
                h: vec![0.1, 0.2],
                ..Columns::default()
            },
            Meta::default(),
        )
        .unwrap()
    }

    #[test]
    fn dataframe_shares_the_arrow_buffers() {
        let s = snap();
        let df = to_dataframe(&s).unwrap();
        let x = df.column("x").unwrap().f64().unwrap();
        let pl_ptr = x.cont_slice().unwrap().as_ptr();
        assert_eq!(pl_ptr, s.f64s("x").unwrap().as_ptr());
        let ids = df.column("id").unwrap().u64().unwrap();
        assert_eq!(ids.cont_slice().unwrap(), &[1, 2]);
    }

    #[test]
    fn cylindrical_columns_match_hand_values() {
        let s = snap();
        let df = with_cylindrical(to_lazy(&s).unwrap(), [0.0, 0.0, 0.0], true)
            .collect()
            .unwrap();
        let get = |c: &str| {
            df.column(c)
                .unwrap()
                .f64()
                .unwrap()
                .into_no_null_iter()
                .collect::<Vec<_>>()
        };
        // Particle 0: r = (3, 4), v = (-4, 3) is purely azimuthal, |v| = 5.
        // Particle 1: r = (0, -2), v = (1, 0): v_theta = (x vy - y vx)/R = 1.
        assert_eq!(get("R"), [5.0, 2.0]);
        assert!(get("vR")[0].abs() < 1e-15 && get("vR")[1].abs() < 1e-15);
        assert!((get("vtheta")[0] - 5.0).abs() < 1e-15);
        assert!((get("vtheta")[1] - 1.0).abs() < 1e-15);
        assert!((get("theta")[1] + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
