//! Reading scenario and front files, writing JSON.
//!
//! Front files are read leniently: only `algorithm` (optional) and `front` (each
//! point's `time`, `cost`, `robot_count` and optional `robots`) are used, and other
//! fields are ignored so that files of newer versions (more timings, notes) still
//! read. What is read is validated, with the JSON path of a bad field.
use super::error::CliError;
use crate::core::model::{FieldError, Scenario};
use crate::core::pareto::Point;
use serde::Deserialize;
use std::path::Path;

/// Reads a file as UTF-8 text.
pub fn read_text(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|source| CliError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads, parses and validates a scenario file.
pub fn read_scenario(path: &Path) -> Result<Scenario, CliError> {
    let text = read_text(path)?;
    Scenario::from_json(&text).map_err(|error| CliError::Scenario {
        path: path.to_path_buf(),
        error,
    })
}

/// One point of a front file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct FrontPoint {
    /// Member ids (optional in the file).
    #[serde(default)]
    pub robots: Vec<String>,
    /// Arrival time, seconds.
    pub time: f64,
    /// Total cost.
    pub cost: f64,
    /// Number of members.
    pub robot_count: usize,
}

impl FrontPoint {
    /// The objective vector `[time, cost, robot_count]`.
    pub fn point(&self) -> Point {
        [self.time, self.cost, self.robot_count as f64]
    }
}

/// The part of a front file the `metrics` command uses.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct FrontFile {
    /// Which algorithm produced it (optional).
    #[serde(default)]
    pub algorithm: Option<String>,
    /// The front.
    pub front: Vec<FrontPoint>,
}

impl FrontFile {
    /// Parses and validates front-file JSON: every `time` and `cost` finite and
    /// `>= 0`, `robot_count >= 1`, and equal to the length of `robots` when that is
    /// given.
    pub fn from_json(text: &str) -> Result<FrontFile, FieldError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: FrontFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." { String::from("$") } else { path };
            FieldError::new(path, e.into_inner().to_string())
        })?;
        for (i, p) in file.front.iter().enumerate() {
            for (name, x) in [("time", p.time), ("cost", p.cost)] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(FieldError::new(
                        format!("front[{i}].{name}"),
                        format!("must be a finite number >= 0, got {x}"),
                    ));
                }
            }
            if p.robot_count == 0 {
                return Err(FieldError::new(
                    format!("front[{i}].robot_count"),
                    "must be >= 1 (the empty coalition is never feasible)",
                ));
            }
            if !p.robots.is_empty() && p.robots.len() != p.robot_count {
                return Err(FieldError::new(
                    format!("front[{i}].robot_count"),
                    format!(
                        "is {} but `robots` lists {} ids",
                        p.robot_count,
                        p.robots.len()
                    ),
                ));
            }
        }
        Ok(file)
    }

    /// The objective vectors of the front.
    pub fn points(&self) -> Vec<Point> {
        self.front.iter().map(FrontPoint::point).collect()
    }
}

/// Reads a teams file: a JSON list of sub-task teams (`name`, `robots`,
/// `covered`), the `subtasks` of a front file.
pub fn read_teams(path: &Path) -> Result<Vec<crate::core::solve::SubTaskSplit>, CliError> {
    let text = read_text(path)?;
    let de = &mut serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(de).map_err(|e| CliError::Front {
        path: path.to_path_buf(),
        error: FieldError::new(e.path().to_string(), e.into_inner().to_string()),
    })
}

/// Reads, parses and validates a front file.
pub fn read_front(path: &Path) -> Result<FrontFile, CliError> {
    let text = read_text(path)?;
    FrontFile::from_json(&text).map_err(|error| CliError::Front {
        path: path.to_path_buf(),
        error,
    })
}

/// Containers nested deeper than this are written on one line by [`to_json`].
pub const PRETTY_DEPTH: usize = 2;

/// A JSON formatter that indents the outer `max` levels of containers (two spaces,
/// one entry per line) and writes deeper ones on one line (`{"id": "r0", "sensing":
/// [1.0, 0.0, 2.0]}`). A scenario then has one robot per line and a front file one
/// coalition per line, which keeps large files readable and diffable.
#[derive(Debug)]
struct Layered {
    max: usize,
    /// Per open container: (pretty, has a value yet).
    stack: Vec<(bool, bool)>,
}

impl Layered {
    fn new(max: usize) -> Self {
        Layered {
            max,
            stack: Vec::new(),
        }
    }

    fn indent<W: ?Sized + std::io::Write>(&self, w: &mut W) -> std::io::Result<()> {
        for _ in 0..self.stack.len() {
            w.write_all(b"  ")?;
        }
        Ok(())
    }

    fn open<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        bracket: &[u8],
    ) -> std::io::Result<()> {
        let pretty = self.stack.len() < self.max && self.stack.last().is_none_or(|s| s.0);
        self.stack.push((pretty, false));
        w.write_all(bracket)
    }

    fn close<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        bracket: &[u8],
    ) -> std::io::Result<()> {
        let (pretty, has_value) = self.stack.pop().unwrap_or((false, false));
        if pretty && has_value {
            w.write_all(b"\n")?;
            self.indent(w)?;
        }
        w.write_all(bracket)
    }

    fn entry<W: ?Sized + std::io::Write>(&mut self, w: &mut W, first: bool) -> std::io::Result<()> {
        let pretty = self.stack.last().is_some_and(|s| s.0);
        if pretty {
            w.write_all(if first { b"\n" } else { b",\n" })?;
            self.indent(w)
        } else if first {
            Ok(())
        } else {
            w.write_all(b", ")
        }
    }

    fn entered(&mut self) {
        if let Some(top) = self.stack.last_mut() {
            top.1 = true;
        }
    }
}

impl serde_json::ser::Formatter for Layered {
    fn begin_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.open(w, b"[")
    }
    fn end_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.close(w, b"]")
    }
    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.entry(w, first)
    }
    fn end_array_value<W: ?Sized + std::io::Write>(&mut self, _: &mut W) -> std::io::Result<()> {
        self.entered();
        Ok(())
    }
    fn begin_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.open(w, b"{")
    }
    fn end_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.close(w, b"}")
    }
    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.entry(w, first)
    }
    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }
    fn end_object_value<W: ?Sized + std::io::Write>(&mut self, _: &mut W) -> std::io::Result<()> {
        self.entered();
        Ok(())
    }
}

/// JSON with the outer [`PRETTY_DEPTH`] levels indented and deeper containers on
/// one line, with a final newline. Deterministic: the same value gives the same
/// bytes.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String, CliError> {
    let mut buf = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, Layered::new(PRETTY_DEPTH));
    value.serialize(&mut ser)?;
    buf.push(b'\n');
    // serde_json writes valid UTF-8 only.
    Ok(String::from_utf8_lossy(&buf).into_owned())
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), CliError> {
    let text = to_json(value)?;
    std::fs::write(path, text).map_err(|source| CliError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_file_paths() {
        let ok = r#"{"algorithm":"x","front":[{"robots":["a"],"time":1,"cost":2,"robot_count":1}],"extra":1}"#;
        let f = FrontFile::from_json(ok).unwrap();
        assert_eq!(f.points(), vec![[1.0, 2.0, 1.0]]);
        let bad = ok.replace("\"cost\":2", "\"cost\":-2");
        assert_eq!(
            FrontFile::from_json(&bad).unwrap_err().path,
            "front[0].cost"
        );
        let bad = ok.replace("\"robot_count\":1", "\"robot_count\":2");
        assert_eq!(
            FrontFile::from_json(&bad).unwrap_err().path,
            "front[0].robot_count"
        );
        let bad = ok.replace("\"time\":1", "\"time\":\"soon\"");
        assert_eq!(
            FrontFile::from_json(&bad).unwrap_err().path,
            "front[0].time"
        );
        assert_eq!(FrontFile::from_json("").unwrap_err().path, "$");
        assert_eq!(FrontFile::from_json("{}").unwrap_err().path, "$");
    }

    #[test]
    fn layered_json_layout() {
        let v =
            serde_json::json!({"a": [{"x": [1, 2], "y": {}}, {"x": []}], "b": {"c": 1}, "e": []});
        let text = to_json(&v).unwrap();
        let want = "{\n  \"a\": [\n    {\"x\": [1, 2], \"y\": {}},\n    {\"x\": []}\n  ],\n  \"b\": {\n    \"c\": 1\n  },\n  \"e\": []\n}\n";
        assert_eq!(text, want);
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
    }
}
