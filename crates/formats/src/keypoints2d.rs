//! One camera's 2D keypoints over a recording, from the files the pose estimators of the field
//! write, and a rig's folder of them.
//!
//! - **DeepLabCut's CSV** (single animal): three header rows, `scorer`, `bodyparts` and
//!   `coords` (`x`, `y`, `likelihood` per body part), then one row per frame whose first cell
//!   is the frame's index (or its image's path). Multi-animal files (a fourth header row,
//!   `individuals`) are refused. anipose's `pose-2d` files are DeepLabCut's HDF5 tables; read
//!   them with pandas and write them as CSV (`pandas.read_hdf(f).to_csv(g)`), which gives this
//!   layout.
//! - **A plain CSV**, one row per frame and joint: `frame,joint,x,y[,score]` (with that
//!   header), missing rows or empty cells for joints not detected.
//!
//! Pixels are as the files give them (the image's top-left corner at `(0, 0)`, as OpenCV
//! and the calibration use them).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::FormatError;

/// One camera's keypoints: `frames x joints` detections, each `(x, y, score)` in pixels (score
/// in `[0, 1]`, 1 when the file gives none), `None` where the joint was not detected.
#[derive(Debug, Clone, PartialEq)]
pub struct Keypoints2d {
    /// The joints (body parts), in the file's order.
    pub joints: Vec<String>,
    /// Per frame, per joint.
    pub frames: Vec<Vec<Option<[f64; 3]>>>,
}

impl Keypoints2d {
    /// Reads a DeepLabCut CSV or a plain `frame,joint,x,y[,score]` CSV (told apart by the
    /// first cell: `scorer` for DeepLabCut's).
    ///
    /// # Errors
    /// A file that cannot be read, or a row or cell that does not fit the layout, naming the
    /// file, the line and the column.
    pub fn read(path: &Path) -> Result<Self, FormatError> {
        let text = crate::read_text(path)?;
        Self::parse(&path.display().to_string(), &text)
    }

    /// [`Keypoints2d::read`] of `text`, the file `name`.
    ///
    /// # Errors
    /// As [`Keypoints2d::read`].
    pub fn parse(name: &str, text: &str) -> Result<Self, FormatError> {
        let first = text.lines().next().unwrap_or_default();
        if first.split(',').next().map(str::trim) == Some("scorer") {
            parse_deeplabcut(name, text)
        } else {
            parse_plain(name, text)
        }
    }

    /// The keypoints as DeepLabCut's single-animal CSV, `scorer` named in its first row: what
    /// [`Keypoints2d::read`] reads back (`NaN` for a joint not detected; numbers written
    /// exactly, so the round trip loses nothing).
    pub fn to_deeplabcut_csv(&self, scorer: &str) -> String {
        use std::fmt::Write as _;
        let mut out = String::from("scorer");
        for _ in 0..3 * self.joints.len() {
            let _ = write!(out, ",{scorer}");
        }
        out.push_str("\nbodyparts");
        for joint in &self.joints {
            let _ = write!(out, ",{joint},{joint},{joint}");
        }
        out.push_str("\ncoords");
        for _ in &self.joints {
            out.push_str(",x,y,likelihood");
        }
        out.push('\n');
        for (f, frame) in self.frames.iter().enumerate() {
            let _ = write!(out, "{f}");
            for detection in frame {
                match detection {
                    Some([x, y, score]) => {
                        let _ = write!(out, ",{x:?},{y:?},{score:?}");
                    }
                    None => out.push_str(",NaN,NaN,NaN"),
                }
            }
            out.push('\n');
        }
        out
    }

    /// The same keypoints with joints renamed by `map` (file name to new name); joints the map
    /// does not name are dropped.
    ///
    /// # Errors
    /// A map naming a joint the file does not have.
    pub fn renamed(&self, map: &BTreeMap<String, String>) -> Result<Self, String> {
        let mut keep = Vec::new();
        for (from, to) in map {
            let k = self.joints.iter().position(|j| j == from).ok_or_else(|| {
                format!("the joint map names `{from}`, which is not among {:?}", self.joints)
            })?;
            keep.push((k, to.clone()));
        }
        keep.sort_by_key(|(k, _)| *k);
        Ok(Self {
            joints: keep.iter().map(|(_, to)| to.clone()).collect(),
            frames: self.frames.iter().map(|f| keep.iter().map(|(k, _)| f[*k]).collect()).collect(),
        })
    }
}

fn cell_error(name: &str, line: usize, message: String) -> FormatError {
    FormatError { location: format!("{name}: line {line}"), message }
}

/// A number cell: `None` when empty or NaN (DeepLabCut writes NaN for a joint not found).
fn number(name: &str, line: usize, column: usize, cell: &str) -> Result<Option<f64>, FormatError> {
    let cell = cell.trim();
    if cell.is_empty() || cell.eq_ignore_ascii_case("nan") {
        return Ok(None);
    }
    match cell.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(cell_error(name, line, format!("column {column}: `{cell}` is not a number"))),
    }
}

fn parse_deeplabcut(name: &str, text: &str) -> Result<Keypoints2d, FormatError> {
    let lines: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    if lines.len() < 3 {
        return Err(cell_error(
            name,
            lines.len(),
            "expected the header rows scorer, bodyparts, coords".into(),
        ));
    }
    if lines[1].first().map(|c| c.trim()) == Some("individuals") {
        return Err(cell_error(
            name,
            2,
            "a multi-animal DeepLabCut file (an `individuals` row); export one individual".into(),
        ));
    }
    let (parts, coords) = (&lines[1], &lines[2]);
    if parts.first().map(|c| c.trim()) != Some("bodyparts")
        || coords.first().map(|c| c.trim()) != Some("coords")
        || parts.len() != coords.len()
        || (parts.len() - 1) % 3 != 0
    {
        return Err(cell_error(
            name,
            2,
            "expected rows `bodyparts,<part> x3...` and `coords,x,y,likelihood...`".into(),
        ));
    }
    let mut joints = Vec::new();
    for (j, triple) in coords[1..].chunks(3).enumerate() {
        let part = parts[1 + 3 * j].trim();
        let same = parts[1 + 3 * j..4 + 3 * j].iter().all(|p| p.trim() == part);
        let order: Vec<&str> = triple.iter().map(|c| c.trim()).collect();
        if !same || order != ["x", "y", "likelihood"] {
            return Err(cell_error(
                name,
                3,
                format!(
                    "columns {}..{}: expected `{part}` x, y, likelihood, got {order:?}",
                    2 + 3 * j,
                    4 + 3 * j
                ),
            ));
        }
        joints.push(part.to_string());
    }
    let mut frames = Vec::new();
    for (i, row) in lines.iter().enumerate().skip(3) {
        let line = i + 1;
        if row.len() == 1 && row[0].trim().is_empty() {
            continue;
        }
        if row.len() != parts.len() {
            return Err(cell_error(
                name,
                line,
                format!("{} cells, the header has {}", row.len(), parts.len()),
            ));
        }
        let mut frame = Vec::with_capacity(joints.len());
        for j in 0..joints.len() {
            let at = 1 + 3 * j;
            let x = number(name, line, at + 1, row[at])?;
            let y = number(name, line, at + 2, row[at + 1])?;
            let score = number(name, line, at + 3, row[at + 2])?;
            frame.push(match (x, y) {
                (Some(x), Some(y)) => Some([x, y, score.unwrap_or(1.0)]),
                _ => None,
            });
        }
        frames.push(frame);
    }
    Ok(Keypoints2d { joints, frames })
}

fn parse_plain(name: &str, text: &str) -> Result<Keypoints2d, FormatError> {
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> =
        lines.next().map(|(_, l)| l.split(',').map(str::trim).collect()).unwrap_or_default();
    let with_score = match header.as_slice() {
        ["frame", "joint", "x", "y"] => false,
        ["frame", "joint", "x", "y", "score"] => true,
        _ => {
            return Err(cell_error(
                name,
                1,
                format!(
                    "expected the header `frame,joint,x,y[,score]` (or DeepLabCut's `scorer` rows), got {header:?}"
                ),
            ));
        }
    };
    let mut joints: Vec<String> = Vec::new();
    let mut rows: Vec<(usize, usize, Option<[f64; 3]>)> = Vec::new();
    for (i, line) in lines {
        let line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(cell_error(
                name,
                line_no,
                format!("{} cells, the header has {}", cells.len(), header.len()),
            ));
        }
        let frame: usize = cells[0].trim().parse().map_err(|_| {
            cell_error(
                name,
                line_no,
                format!("column 1: frame `{}` is not a whole number", cells[0].trim()),
            )
        })?;
        let joint = cells[1].trim();
        if joint.is_empty() {
            return Err(cell_error(name, line_no, "column 2: no joint name".into()));
        }
        let j = match joints.iter().position(|k| k == joint) {
            Some(j) => j,
            None => {
                joints.push(joint.to_string());
                joints.len() - 1
            }
        };
        let x = number(name, line_no, 3, cells[2])?;
        let y = number(name, line_no, 4, cells[3])?;
        let score = if with_score { number(name, line_no, 5, cells[4])? } else { None };
        if let Some(s) = score.filter(|s| !(0.0..=1.0).contains(s)) {
            return Err(cell_error(
                name,
                line_no,
                format!("column 5: score {s} is outside [0, 1]"),
            ));
        }
        rows.push((frame, j, x.zip(y).map(|(x, y)| [x, y, score.unwrap_or(1.0)])));
    }
    let count = rows.iter().map(|r| r.0 + 1).max().unwrap_or(0);
    let mut frames = vec![vec![None; joints.len()]; count];
    for (frame, j, value) in rows {
        frames[frame][j] = value;
    }
    Ok(Keypoints2d { joints, frames })
}

/// The keypoint file of each named camera in `dir`: the one `.csv` file whose name (without
/// the extension) ends with the camera's name, as anipose names a camera's files
/// (`vid-camA.csv` for camera `A`).
///
/// # Errors
/// A folder that cannot be listed, or a camera with no such file or more than one.
pub fn camera_files(dir: &Path, cameras: &[&str]) -> Result<Vec<PathBuf>, FormatError> {
    let entries = std::fs::read_dir(dir).map_err(|e| FormatError {
        location: dir.display().to_string(),
        message: format!("cannot list the folder: {e}"),
    })?;
    let mut csvs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    csvs.sort();
    cameras
        .iter()
        .map(|camera| {
            let matches: Vec<&PathBuf> = csvs
                .iter()
                .filter(|p| {
                    p.file_stem().and_then(|s| s.to_str()).is_some_and(|s| s.ends_with(camera))
                })
                .collect();
            match matches.as_slice() {
                [one] => Ok((*one).clone()),
                [] => Err(FormatError {
                    location: dir.display().to_string(),
                    message: format!(
                        "no .csv file whose name ends with camera `{camera}` (found {})",
                        names(&csvs)
                    ),
                }),
                many => Err(FormatError {
                    location: dir.display().to_string(),
                    message: format!(
                        "{} files end with camera `{camera}`: {}",
                        many.len(),
                        names(&many.iter().map(|p| (*p).clone()).collect::<Vec<_>>())
                    ),
                }),
            }
        })
        .collect()
}

fn names(paths: &[PathBuf]) -> String {
    if paths.is_empty() {
        return "none".into();
    }
    paths.iter().filter_map(|p| p.file_name()?.to_str()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    const DLC: &str =
        "scorer,DLC_resnet50,DLC_resnet50,DLC_resnet50,DLC_resnet50,DLC_resnet50,DLC_resnet50
bodyparts,nose,nose,nose,tail,tail,tail
coords,x,y,likelihood,x,y,likelihood
0,10.5,20.25,0.9,30,40,0.2
1,NaN,NaN,NaN,31,41,0.95
";

    #[test]
    fn deeplabcut_and_plain_csv_read_the_same_keypoints() {
        let dlc = Keypoints2d::parse("a.csv", DLC).unwrap();
        assert_eq!(dlc.joints, ["nose", "tail"]);
        assert_eq!(dlc.frames[0][0], Some([10.5, 20.25, 0.9]));
        assert_eq!(dlc.frames[1][0], None);
        let plain = Keypoints2d::parse(
            "b.csv",
            "frame,joint,x,y,score\n0,nose,10.5,20.25,0.9\n0,tail,30,40,0.2\n1,tail,31,41,0.95\n",
        )
        .unwrap();
        assert_eq!(plain, dlc);
        let map = BTreeMap::from([("tail".to_string(), "pelvis".to_string())]);
        let renamed = dlc.renamed(&map).unwrap();
        assert_eq!(renamed.joints, ["pelvis"]);
        assert_eq!(renamed.frames[1], vec![Some([31.0, 41.0, 0.95])]);
        assert!(
            dlc.renamed(&BTreeMap::from([("ear".into(), "x".into())]))
                .unwrap_err()
                .contains("`ear`")
        );
        // Written back as DeepLabCut's CSV, read again, the same.
        let written = dlc.to_deeplabcut_csv("DLC_resnet50");
        assert_eq!(
            written,
            DLC.replace("30,40,0.2", "30.0,40.0,0.2").replace("31,41", "31.0,41.0")
        );
        assert_eq!(Keypoints2d::parse("c.csv", &written).unwrap(), dlc);
        // DeepLabCut on Windows writes CRLF line ends.
        assert_eq!(Keypoints2d::parse("w.csv", &DLC.replace('\n', "\r\n")).unwrap(), dlc);
    }

    #[test]
    fn bad_keypoint_files_name_the_line_and_column() {
        let error = |text: &str| Keypoints2d::parse("k.csv", text).unwrap_err().to_string();
        assert_eq!(
            error(&DLC.replace("31,41", "31,x41")),
            "k.csv: line 5: column 6: `x41` is not a number"
        );
        assert!(error(&DLC.replace("bodyparts", "individuals")).contains("multi-animal"));
        assert!(
            error("frame,joint,x,y,score\n0,nose,1,2,1.5\n")
                .contains("score 1.5 is outside [0, 1]")
        );
        assert!(error("a,b\n").contains("expected the header `frame,joint,x,y[,score]`"));
    }
}
