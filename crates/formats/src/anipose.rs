//! anipose's rig calibration, `calibration.toml` (aniposelib 0.8's `CameraGroup.dump`, which
//! FreeMoCap writes too), read into [`RigCamera`]s and written back.
//!
//! One table per camera (`[cam_0]`, `[cam_1]`, ...) and an optional `[metadata]` table:
//!
//! ```toml
//! [cam_0]
//! name = "A"                     # the camera's name, which its keypoint file's name ends with
//! size = [1280, 720]             # width, height, pixels
//! matrix = [[1000.0, 0.0, 640.0], [0.0, 1010.0, 360.0], [0.0, 0.0, 1.0]]
//! distortions = [-0.3, 0.12, 0.001, -0.002, -0.02]   # OpenCV's k1, k2, p1, p2, k3
//! rotation = [0.1, -0.2, 0.05]   # Rodrigues vector, world to camera, radians
//! translation = [10.0, -20.0, 3000.0]                # world to camera, the rig's unit
//! ```
//!
//! The cameras are taken in the order of their table names sorted as strings, as aniposelib
//! loads them (`cam_10` before `cam_2`). The unit of `translation`, and so of every
//! triangulated point, is the board's square size as the user gave it to anipose's
//! calibration (`board_square_side_length`, usually millimetres). A fisheye camera, skew, or
//! distortion beyond OpenCV's five coefficients is refused, naming the camera and field.

use std::collections::BTreeMap;
use std::path::Path;

use activepose_pose::rig::{Distortion, RigCamera};

use crate::FormatError;

/// Reads a `calibration.toml` file.
///
/// # Errors
/// A file that cannot be read or parsed, or a camera table with a field missing, of the wrong
/// shape or out of range, each naming the file, the table and the field.
pub fn read_calibration(path: &Path) -> Result<Vec<RigCamera>, FormatError> {
    let text = crate::read_text(path)?;
    parse_calibration(&path.display().to_string(), &text)
}

/// [`read_calibration`] of `text`, the file `name`.
///
/// # Errors
/// As [`read_calibration`].
pub fn parse_calibration(name: &str, text: &str) -> Result<Vec<RigCamera>, FormatError> {
    let table: toml::Table = text.parse().map_err(|e| FormatError {
        location: name.into(),
        message: format!("not valid TOML: {e}"),
    })?;
    // BTreeMap's order of String keys is Python's `sorted` of the same ASCII names.
    let cameras: BTreeMap<&String, &toml::Value> =
        table.iter().filter(|(key, _)| key.as_str() != "metadata").collect();
    if cameras.is_empty() {
        return Err(FormatError {
            location: name.into(),
            message: "no camera table (anipose writes [cam_0], [cam_1], ...)".into(),
        });
    }
    cameras.into_iter().map(|(key, value)| camera(&format!("{name}: [{key}]"), value)).collect()
}

/// One camera table.
fn camera(at: &str, value: &toml::Value) -> Result<RigCamera, FormatError> {
    let fail =
        |field: &str, message: String| FormatError { location: format!("{at}.{field}"), message };
    let table = value.as_table().ok_or_else(|| FormatError {
        location: at.into(),
        message: "not a table of camera fields".into(),
    })?;
    if table.get("fisheye").and_then(toml::Value::as_bool) == Some(true) {
        return Err(fail(
            "fisheye",
            "fisheye cameras are not supported (OpenCV's pinhole model only)".into(),
        ));
    }
    let numbers = |field: &str, len: usize| -> Result<Vec<f64>, FormatError> {
        let array = table
            .get(field)
            .ok_or_else(|| fail(field, "missing".into()))?
            .as_array()
            .ok_or_else(|| fail(field, format!("expected an array of {len} numbers")))?;
        let values: Vec<f64> = array
            .iter()
            .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .collect::<Option<_>>()
            .ok_or_else(|| fail(field, format!("expected an array of {len} numbers")))?;
        if values.len() != len || !values.iter().all(|v| v.is_finite()) {
            return Err(fail(field, format!("expected {len} finite numbers, got {values:?}")));
        }
        Ok(values)
    };
    let name = match table.get("name") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(toml::Value::Integer(i)) => i.to_string(),
        Some(_) => return Err(fail("name", "expected a string".into())),
        None => return Err(fail("name", "missing".into())),
    };
    let size = numbers("size", 2)?;
    if !size.iter().all(|&s| s >= 1.0 && s.fract() == 0.0) {
        return Err(fail(
            "size",
            format!("expected two whole numbers of pixels >= 1, got {size:?}"),
        ));
    }
    let rows = table
        .get("matrix")
        .and_then(toml::Value::as_array)
        .filter(|rows| rows.len() == 3)
        .ok_or_else(|| fail("matrix", "expected 3 rows of 3 numbers".into()))?;
    let mut k = [[0.0; 3]; 3];
    for (i, row) in rows.iter().enumerate() {
        let row: Vec<f64> = row
            .as_array()
            .and_then(|r| {
                r.iter()
                    .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                    .collect()
            })
            .filter(|r: &Vec<f64>| r.len() == 3 && r.iter().all(|v| v.is_finite()))
            .ok_or_else(|| fail("matrix", "expected 3 rows of 3 finite numbers".into()))?;
        k[i].copy_from_slice(&row);
    }
    if k[0][1] != 0.0 || k[1][0] != 0.0 || k[2] != [0.0, 0.0, 1.0] {
        return Err(fail(
            "matrix",
            format!("expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {k:?}"),
        ));
    }
    if k[0][0] <= 0.0 || k[1][1] <= 0.0 {
        return Err(fail(
            "matrix",
            format!("focal lengths must be positive, got {} and {}", k[0][0], k[1][1]),
        ));
    }
    let d = match table.get("distortions").and_then(toml::Value::as_array).map(Vec::len) {
        Some(4) => {
            let mut d = numbers("distortions", 4)?;
            d.push(0.0);
            d
        }
        Some(n) if n > 5 => {
            let d = numbers("distortions", n)?;
            if d[5..].iter().any(|&v| v != 0.0) {
                return Err(fail(
                    "distortions",
                    format!("only OpenCV's k1, k2, p1, p2, k3 are supported; got {d:?}"),
                ));
            }
            d[..5].to_vec()
        }
        _ => numbers("distortions", 5)?,
    };
    let rotation = numbers("rotation", 3)?;
    let translation = numbers("translation", 3)?;
    Ok(RigCamera {
        name,
        size_px: [size[0] as u32, size[1] as u32],
        focal_px: [k[0][0], k[1][1]],
        principal_px: [k[0][2], k[1][2]],
        distortion: Distortion { k1: d[0], k2: d[1], p1: d[2], p2: d[3], k3: d[4] },
        rotation: [rotation[0], rotation[1], rotation[2]],
        translation: [translation[0], translation[1], translation[2]],
    })
}

/// `cameras` as a `calibration.toml` that aniposelib's `CameraGroup.load` reads (tables
/// `cam_0`, `cam_1`, ... in the given order; with more than ten cameras aniposelib, sorting the
/// names as strings, would reorder them, so the tables are zero-padded then: `cam_00`).
pub fn calibration_toml(cameras: &[RigCamera]) -> String {
    let width = if cameras.len() > 10 { cameras.len().to_string().len() } else { 1 };
    let mut out = String::new();
    for (i, c) in cameras.iter().enumerate() {
        let d = c.distortion;
        let name = toml::Value::String(c.name.clone());
        out.push_str(&format!(
            "[cam_{i:0width$}]\nname = {name}\nsize = [{}, {}]\nmatrix = [[{:?}, 0.0, {:?}], [0.0, {:?}, {:?}], [0.0, 0.0, 1.0]]\ndistortions = [{:?}, {:?}, {:?}, {:?}, {:?}]\nrotation = [{:?}, {:?}, {:?}]\ntranslation = [{:?}, {:?}, {:?}]\n\n",
            c.size_px[0],
            c.size_px[1],
            c.focal_px[0],
            c.principal_px[0],
            c.focal_px[1],
            c.principal_px[1],
            d.k1,
            d.k2,
            d.p1,
            d.p2,
            d.k3,
            c.rotation[0],
            c.rotation[1],
            c.rotation[2],
            c.translation[0],
            c.translation[1],
            c.translation[2],
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const ANIPOSE: &str = r#"
[cam_1]
name = "B"
size = [ 1280, 720,]
matrix = [ [ 900.0, 0.0, 640.0,], [ 0.0, 900.0, 360.0,], [ 0.0, 0.0, 1.0,],]
distortions = [ -0.1, 0.0, 0.0, 0.0, 0.0,]
rotation = [ 0.0, 0.5, 0.0,]
translation = [ 0.0, 0.0, 2000.0,]

[cam_0]
name = "A"
size = [ 1280, 720,]
matrix = [ [ 1000.0, 0.0, 640.0,], [ 0.0, 1010.0, 360.0,], [ 0.0, 0.0, 1.0,],]
distortions = [ -0.3, 0.12, 0.001, -0.002, -0.02,]
rotation = [ 0.1, -0.2, 0.05,]
translation = [ 10.0, -20.0, 3000.0,]

[metadata]
adjusted = false
"#;

    #[test]
    fn an_anipose_calibration_reads_in_sorted_order_and_round_trips() {
        let cameras = parse_calibration("calibration.toml", ANIPOSE).unwrap();
        assert_eq!(cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["A", "B"]);
        assert_eq!(cameras[0].focal_px, [1000.0, 1010.0]);
        assert_eq!(cameras[0].distortion.k3, -0.02);
        assert_eq!(cameras[1].rotation, [0.0, 0.5, 0.0]);
        let again = parse_calibration("again", &calibration_toml(&cameras)).unwrap();
        assert_eq!(again, cameras);
    }

    #[test]
    fn bad_calibrations_name_the_camera_and_field() {
        let error = |text: &str| parse_calibration("c.toml", text).unwrap_err().to_string();
        let skewed = ANIPOSE.replace("[ [ 900.0, 0.0, 640.0,]", "[ [ 900.0, 2.0, 640.0,]");
        assert!(
            error(&skewed).starts_with("c.toml: [cam_1].matrix: expected [[fx, 0, cx]"),
            "{}",
            error(&skewed)
        );
        let short = ANIPOSE.replace("rotation = [ 0.0, 0.5, 0.0,]", "rotation = [ 0.0, 0.5,]");
        assert!(
            error(&short).contains("[cam_1].rotation: expected 3 finite numbers"),
            "{}",
            error(&short)
        );
        let fisheye = ANIPOSE.replace("name = \"B\"", "name = \"B\"\nfisheye = true");
        assert!(error(&fisheye).contains("[cam_1].fisheye"), "{}", error(&fisheye));
        let eight = ANIPOSE
            .replace("[ -0.1, 0.0, 0.0, 0.0, 0.0,]", "[ -0.1, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0]");
        assert!(error(&eight).contains("only OpenCV's k1, k2, p1, p2, k3"), "{}", error(&eight));
        assert!(error("[metadata]\nx = 1").contains("no camera table"));
        assert!(error("[cam_0").contains("not valid TOML"));
    }
}
