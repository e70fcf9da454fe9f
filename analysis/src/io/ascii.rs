//! SPLASH-style ASCII column files.
//!
//! Whitespace-separated numbers, one particle per line; lines starting with
//! `#` are comments. The column names come from `--ascii-columns` when given, else
//! from a header: a line of names before the data, or the last comment line
//! before the data whose number of names equals the number of data columns
//! (SPLASH and many small codes write `# x y z ...`). Names are matched to
//! the canonical schema case-insensitively, with the usual aliases (`mass`
//! for `m`, `density` for `rho`, `v_x` for `vx`, `iorig` for `id`, ...);
//! unknown names and `-` skip a column. Fortran `D` exponents are accepted.

use std::path::Path;

use super::ReadOptions;
use crate::error::{Error, Result};
use crate::meta::{Meta, SourceFormat};
use crate::param::Param;
use crate::snapshot::{Columns, Snapshot};

/// The canonical column a header name stands for.
fn canonical(name: &str) -> Option<&'static str> {
    let n = name.to_ascii_lowercase().replace(['_', '-'], "");
    Some(match n.as_str() {
        "id" | "iorig" | "pid" | "particleid" => "id",
        "x" => "x",
        "y" => "y",
        "z" => "z",
        "vx" => "vx",
        "vy" => "vy",
        "vz" => "vz",
        "m" | "mass" | "particlemass" => "m",
        "h" | "smoothinglength" | "hsml" => "h",
        "rho" | "density" => "rho",
        "ax" => "ax",
        "ay" => "ay",
        "az" => "az",
        "itype" | "type" => "itype",
        _ => return None,
    })
}

fn parse_number(tok: &str) -> Option<f64> {
    tok.parse::<f64>()
        .ok()
        .or_else(|| tok.replace(['D', 'd'], "e").parse::<f64>().ok())
}

/// Reads an ASCII column file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, opts).map_err(|e| match e {
        Unparsed::Data(what) => Error::format(path, what),
        Unparsed::Names(what) => Error::format_needing(path, Param::AsciiColumns, what),
    })
}

/// Why the text of an ASCII column file does not parse.
#[derive(Debug)]
enum Unparsed {
    /// The numbers are wrong (naming the line).
    Data(String),
    /// The column names are missing or wrong: naming the columns in the
    /// call mends it.
    Names(String),
}

impl From<String> for Unparsed {
    fn from(what: String) -> Self {
        Unparsed::Data(what)
    }
}

/// Parses the text of an ASCII column file; errors name the line.
fn parse(text: &str, opts: &ReadOptions) -> std::result::Result<Snapshot, Unparsed> {
    let mut comment_header: Option<Vec<&str>> = None;
    let mut names: Option<Vec<String>> = opts.ascii_columns.clone();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut ncol = 0;
    for (lineno, line) in text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())) {
        if line.is_empty() {
            continue;
        }
        if let Some(c) = line.strip_prefix('#') {
            if rows.is_empty() {
                comment_header = Some(c.split_whitespace().collect());
            }
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        let nums: Option<Vec<f64>> = toks.iter().map(|t| parse_number(t)).collect();
        match nums {
            Some(v) => {
                if rows.is_empty() {
                    ncol = v.len();
                } else if v.len() != ncol {
                    return Err(Unparsed::Data(format!(
                        "line {lineno} has {} numbers, the first data line has {ncol}",
                        v.len()
                    )));
                }
                rows.push(v);
            }
            None if rows.is_empty() && names.is_none() => {
                names = Some(toks.iter().map(|s| s.to_string()).collect());
            }
            None => {
                let bad = toks
                    .iter()
                    .find(|t| parse_number(t).is_none())
                    .unwrap_or(&"");
                return Err(Unparsed::Data(format!(
                    "line {lineno}: `{bad}` is not a number"
                )));
            }
        }
    }
    if rows.is_empty() {
        return Err(Unparsed::Data("no data lines".into()));
    }
    let names = names
        .or_else(|| {
            comment_header
                .filter(|h| h.len() == ncol)
                .map(|h| h.iter().map(|s| s.to_string()).collect())
        })
        .ok_or_else(|| {
            Unparsed::Names(format!(
                "no header line naming the {ncol} columns: name them"
            ))
        })?;
    if names.len() != ncol {
        return Err(Unparsed::Names(format!(
            "{} column names for {ncol} data columns: name them",
            names.len()
        )));
    }
    for (k, name) in names.iter().enumerate() {
        let Some(c) = canonical(name) else { continue };
        if let Some(j) = names[..k].iter().position(|o| canonical(o) == Some(c)) {
            return Err(Unparsed::Names(format!(
                "columns {} (`{}`) and {} (`{name}`) both name `{c}`: rename one, or skip it as `-`",
                j + 1,
                names[j],
                k + 1
            )));
        }
    }
    let mut cols = Columns::default();
    let mut v: [Option<Vec<f64>>; 3] = Default::default();
    let mut a: [Option<Vec<f64>>; 3] = Default::default();
    for (k, name) in names.iter().enumerate() {
        let Some(c) = canonical(name) else { continue };
        if !opts.wants(c) {
            continue;
        }
        let values = || rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
        match c {
            "id" => {
                let ids = rows
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        let x = r[k];
                        (x >= 0.0 && x.fract() == 0.0 && x < u64::MAX as f64)
                            .then_some(x as u64)
                            .ok_or_else(|| {
                                format!("data line {}: id {x} is not a whole number", i + 1)
                            })
                    })
                    .collect::<std::result::Result<Vec<u64>, String>>()?;
                cols.id = Some(ids);
            }
            "itype" => {
                let t = rows
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        let x = r[k];
                        (x.fract() == 0.0 && (-128.0..=127.0).contains(&x))
                            .then_some(x as i8)
                            .ok_or_else(|| {
                                format!("data line {}: itype {x} is not a small integer", i + 1)
                            })
                    })
                    .collect::<std::result::Result<Vec<i8>, String>>()?;
                cols.itype = Some(t);
            }
            "x" => cols.x = values(),
            "y" => cols.y = values(),
            "z" => cols.z = values(),
            "m" => cols.m = values(),
            "h" => cols.h = values(),
            "rho" => cols.rho = Some(values()),
            "vx" => v[0] = Some(values()),
            "vy" => v[1] = Some(values()),
            "vz" => v[2] = Some(values()),
            "ax" => a[0] = Some(values()),
            "ay" => a[1] = Some(values()),
            _ => a[2] = Some(values()),
        }
    }
    for (name, col) in [
        ("x", &cols.x),
        ("y", &cols.y),
        ("z", &cols.z),
        ("m", &cols.m),
        ("h", &cols.h),
    ] {
        if col.is_empty() {
            return Err(Unparsed::Data(format!(
                "no column `{name}` (columns: {})",
                names.join(" ")
            )));
        }
    }
    cols.v = triple(v, "v")?;
    cols.a = triple(a, "a")?;
    Snapshot::from_columns(
        cols,
        Meta {
            source_format: SourceFormat::Ascii,
            provenance: format!("ASCII columns: {}", names.join(" ")),
            ..Meta::default()
        },
    )
    .map_err(|e| Unparsed::Data(e.to_string()))
}

/// All three components or none.
fn triple(
    c: [Option<Vec<f64>>; 3],
    what: &str,
) -> std::result::Result<Option<[Vec<f64>; 3]>, String> {
    match c {
        [Some(x), Some(y), Some(z)] => Ok(Some([x, y, z])),
        [None, None, None] => Ok(None),
        _ => Err(format!(
            "only some of {what}x, {what}y, {what}z are present"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comment_header_and_fortran_exponents() {
        let text = "# made by a test\n# x y z m h density\n1 2 3 1D-3 0.1 5\n4 5 6 1e-3 0.2 6.5\n";
        let s = parse(text, &ReadOptions::default()).unwrap();
        assert_eq!(s.f64s("x").unwrap(), [1.0, 4.0]);
        assert_eq!(s.f64s("m").unwrap(), [1e-3, 1e-3]);
        assert_eq!(s.f64s("rho").unwrap(), [5.0, 6.5]);
        assert!(!s.has("vx"));
    }

    #[test]
    fn columns_option_renames_and_skips() {
        let opts = ReadOptions {
            ascii_columns: Some(["x", "y", "z", "-", "mass", "h"].map(String::from).to_vec()),
            ..ReadOptions::default()
        };
        let s = parse("0 0 1 99 2 0.5\n", &opts).unwrap();
        assert_eq!(s.f64s("m").unwrap(), [2.0]);
        assert_eq!(s.column_names(), ["x", "y", "z", "m", "h"]);
    }

    /// The message of the error of parsing `text`, and whether naming the
    /// columns would mend it.
    fn refusal(text: &str) -> (String, bool) {
        match parse(text, &ReadOptions::default()).unwrap_err() {
            Unparsed::Data(what) => (what, false),
            Unparsed::Names(what) => (what, true),
        }
    }

    #[test]
    fn errors_name_the_line() {
        let (e, _) = refusal("x y z m h\n1 2 3 4 5\n1 2 3 4\n");
        assert_eq!(e, "line 3 has 4 numbers, the first data line has 5");
        let (e, _) = refusal("x y z m h\n1 2 3 4 5\n1 2 nan? 4 5\n");
        assert_eq!(e, "line 3: `nan?` is not a number");
        let (e, _) = refusal("x y z h\n1 2 3 4\n");
        assert!(e.starts_with("no column `m`"), "{e}");
        let (e, _) = refusal("x y z m h\n1 2 3 4 inf\n");
        assert!(e.contains("non-finite"), "{e}");
    }

    #[test]
    fn errors_of_the_column_names_say_that_naming_them_mends_them() {
        let (e, names) = refusal("x y z m h h\n1 2 3 4 0.1 7\n");
        assert!(
            names && e.starts_with("columns 5 (`h`) and 6 (`h`) both name `h`"),
            "{e}"
        );
        let (e, names) = refusal("x y z mass m h\n1 2 3 4 5 0.1\n");
        assert!(
            names && e.starts_with("columns 4 (`mass`) and 5 (`m`) both name `m`"),
            "{e}"
        );
        let (e, names) = refusal("1 2 3 4 5\n");
        assert!(
            names && e == "no header line naming the 5 columns: name them",
            "{e}"
        );
        let (e, names) = refusal("x y z m\n1 2 3 4 5\n");
        assert!(
            names && e == "4 column names for 5 data columns: name them",
            "{e}"
        );
        let (_, names) = refusal("x y z m h\n1 2 3 4 5\n1 2 3 4\n");
        assert!(!names);
    }
}
