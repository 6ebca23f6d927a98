//! Reading and writing JPL camera-model text files.
//!
//! Two layouts are read:
//!
//! * JPL's own (`cmod` files): `#` comment lines, `Model = CAHV | CAHVOR | CAHVORE1 |
//!   CAHVORE2 | CAHVORE3,L [= name]`, `Dimensions = W H`, then `C = x y z` and the other
//!   vector lines. A trailing covariance (`S = …`) and the internal-parameter section
//!   (`Hs =`, `Hc =`, `Vs =`, `Vc =`, `Theta =`, `S internal =`) are ignored.
//! * Vision Workbench's plain variant: a first line of free text that does not start with
//!   `#`, then only the C, A, H, V, O, R lines.
//!
//! Without a `Model` line the kind follows from the vectors present (C A H V → CAHV; with
//! O R → CAHVOR). CAHVORE needs its `Model` line, which carries the type and linearity.
//! Every error names the 1-based line it was found on.

use std::fmt::Write as _;

use nalgebra::Vector3;
use thiserror::Error;

use super::camera::{CahvoreType, CameraError, CameraKind, CameraModel, CameraVectors};

/// A camera-model file that could not be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("line {line}: {message}")]
pub struct ModelFileError {
    /// 1-based line number; 0 when the problem is with the file as a whole.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl ModelFileError {
    fn at(line: usize, message: impl Into<String>) -> Self {
        ModelFileError {
            line,
            message: message.into(),
        }
    }
}

/// A parsed model file: the model and the comment lines it carried.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The camera model.
    pub model: CameraModel,
    /// Comment lines without their leading `#` and one following space, plus the free
    /// first line of a Vision Workbench file.
    pub comments: Vec<String>,
}

/// Parse a camera-model file.
///
/// # Errors
/// [`ModelFileError`] naming the line for an unknown key, a malformed or non-finite
/// number, a duplicated or missing vector line, an unknown model name, vectors that do not
/// fit the stated model, or a degenerate model.
pub fn parse_model_file(text: &str) -> Result<ModelFile, ModelFileError> {
    let mut comments = Vec::new();
    let mut kind: Option<(CameraKind, usize)> = None;
    let mut dims: Option<[u32; 2]> = None;
    // C A H V O R E, each with the line it came from.
    let mut vecs: [Option<(Vector3<f64>, usize)>; 7] = [None; 7];
    let mut seen_content = false;

    for (index, raw) in text.lines().enumerate() {
        let lineno = index + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            comments.push(comment.strip_prefix(' ').unwrap_or(comment).to_string());
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            if !seen_content {
                // Vision Workbench's free-text first line.
                comments.push(line.to_string());
                seen_content = true;
                continue;
            }
            return Err(ModelFileError::at(
                lineno,
                format!("expected `KEY = value`, found {line:?}"),
            ));
        };
        seen_content = true;
        let key = key.trim();
        let value = value.trim();
        match key {
            "Model" => {
                if kind.is_some() {
                    return Err(ModelFileError::at(lineno, "duplicate Model line"));
                }
                kind = Some((parse_model_name(value, lineno)?, lineno));
            }
            "Dimensions" => {
                if dims.is_some() {
                    return Err(ModelFileError::at(lineno, "duplicate Dimensions line"));
                }
                dims = Some(parse_dimensions(value, lineno)?);
            }
            "C" | "A" | "H" | "V" | "O" | "R" | "E" => {
                let slot = match key {
                    "C" => 0,
                    "A" => 1,
                    "H" => 2,
                    "V" => 3,
                    "O" => 4,
                    "R" => 5,
                    _ => 6,
                };
                if vecs[slot].is_some() {
                    return Err(ModelFileError::at(lineno, format!("duplicate {key} line")));
                }
                vecs[slot] = Some((parse_vector(value, lineno, key)?, lineno));
            }
            // The covariance and the internal parameters close the part we read.
            "S" | "S internal" | "Hs" | "Hc" | "Vs" | "Vc" | "Theta" => break,
            other => {
                return Err(ModelFileError::at(lineno, format!("unknown key {other:?}")));
            }
        }
    }

    let [c, a, h, v, o, r, e] = vecs;
    let require = |x: Option<(Vector3<f64>, usize)>, name: &str| {
        x.map(|(v, _)| v)
            .ok_or_else(|| ModelFileError::at(0, format!("missing {name} line")))
    };
    let (kind, kind_line) = match kind {
        Some(k) => k,
        None => {
            if e.is_some() {
                return Err(ModelFileError::at(
                    e.map_or(0, |(_, l)| l),
                    "an E line needs a `Model = CAHVORE<type>` line to give the type and linearity",
                ));
            }
            match (o.is_some(), r.is_some()) {
                (false, false) => (CameraKind::Cahv, 0),
                (true, true) => (CameraKind::Cahvor, 0),
                _ => {
                    return Err(ModelFileError::at(
                        o.or(r).map_or(0, |(_, l)| l),
                        "O and R must appear together",
                    ));
                }
            }
        }
    };
    let (needs_or, needs_e) = match kind {
        CameraKind::Cahv => (false, false),
        CameraKind::Cahvor => (true, false),
        CameraKind::Cahvore { .. } => (true, true),
    };
    for (present, wanted, name) in [(o, needs_or, "O"), (r, needs_or, "R"), (e, needs_e, "E")] {
        if let (Some((_, l)), false) = (present, wanted) {
            return Err(ModelFileError::at(
                l,
                format!(
                    "a {} model has no {name} vector",
                    kind.name().to_uppercase()
                ),
            ));
        }
    }
    let vectors = CameraVectors {
        c: require(c, "C")?,
        a: require(a, "A")?,
        h: require(h, "H")?,
        v: require(v, "V")?,
        o: if needs_or {
            require(o, "O")?
        } else {
            require(a, "A")?
        },
        r: if needs_or {
            require(r, "R")?
        } else {
            Vector3::zeros()
        },
        e: if needs_e {
            require(e, "E")?
        } else {
            Vector3::zeros()
        },
    };
    // A degenerate model names the vector it is about ("H is zero or parallel to A"):
    // the error names that vector's line, else the Model line.
    let line_of = |msg: &str| {
        let first = msg.split([' ', ',']).next().unwrap_or("");
        let slot = ["C", "A", "H", "V", "O", "R", "E"]
            .iter()
            .position(|n| *n == first);
        slot.and_then(|i| [c, a, h, v, o, r, e][i].map(|(_, l)| l))
            .unwrap_or(kind_line)
    };
    let model = CameraModel::new(kind, vectors, dims).map_err(|err| match err {
        CameraError::Degenerate(msg) => ModelFileError::at(line_of(&msg), msg),
        other => ModelFileError::at(kind_line, other.to_string()),
    })?;
    Ok(ModelFile { model, comments })
}

fn parse_model_name(value: &str, lineno: usize) -> Result<CameraKind, ModelFileError> {
    // `CAHVORE3,0.37 = general`: the part after a second `=` is a descriptive name.
    let name = value.split('=').next().unwrap_or("").trim();
    let upper = name.to_ascii_uppercase();
    let (base, param) = match upper.split_once(',') {
        Some((b, p)) => (b.trim().to_string(), Some(p.trim().to_string())),
        None => (upper.trim().to_string(), None),
    };
    let kind = match (base.as_str(), param) {
        ("CAHV", None) => CameraKind::Cahv,
        ("CAHVOR", None) => CameraKind::Cahvor,
        ("CAHVORE1", None) => CameraKind::Cahvore {
            model_type: CahvoreType::Perspective,
            linearity: 1.0,
        },
        ("CAHVORE2", None) => CameraKind::Cahvore {
            model_type: CahvoreType::Fisheye,
            linearity: 0.0,
        },
        ("CAHVORE3", Some(p)) => {
            let linearity: f64 = p.parse().map_err(|_| {
                ModelFileError::at(lineno, format!("linearity {p:?} is not a number"))
            })?;
            if !linearity.is_finite() {
                return Err(ModelFileError::at(lineno, "linearity must be finite"));
            }
            CameraKind::Cahvore {
                model_type: CahvoreType::General,
                linearity,
            }
        }
        ("CAHVORE3", None) => {
            return Err(ModelFileError::at(
                lineno,
                "CAHVORE3 needs its linearity: `Model = CAHVORE3,L`",
            ));
        }
        _ => {
            return Err(ModelFileError::at(
                lineno,
                format!(
                    "unknown model {name:?}; expected CAHV, CAHVOR, CAHVORE1, CAHVORE2 or CAHVORE3,L"
                ),
            ));
        }
    };
    Ok(kind)
}

fn parse_dimensions(value: &str, lineno: usize) -> Result<[u32; 2], ModelFileError> {
    let parts: Vec<&str> = value.split_whitespace().collect();
    if parts.len() != 2 {
        return Err(ModelFileError::at(
            lineno,
            format!("Dimensions needs 2 integers, found {}", parts.len()),
        ));
    }
    let mut out = [0u32; 2];
    for (slot, part) in out.iter_mut().zip(&parts) {
        *slot = part.parse().map_err(|_| {
            ModelFileError::at(
                lineno,
                format!("dimension {part:?} is not a positive integer"),
            )
        })?;
        if *slot == 0 {
            return Err(ModelFileError::at(lineno, "dimensions must be positive"));
        }
    }
    Ok(out)
}

fn parse_vector(value: &str, lineno: usize, key: &str) -> Result<Vector3<f64>, ModelFileError> {
    // Some writers wrap the numbers in parentheses and separate them with commas.
    let cleaned: String = value
        .chars()
        .map(|ch| {
            if matches!(ch, '(' | ')' | ',') {
                ' '
            } else {
                ch
            }
        })
        .collect();
    let parts: Vec<&str> = cleaned.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(ModelFileError::at(
            lineno,
            format!("{key} needs 3 numbers, found {}", parts.len()),
        ));
    }
    let mut out = Vector3::zeros();
    for (i, part) in parts.iter().enumerate() {
        let x: f64 = part
            .parse()
            .map_err(|_| ModelFileError::at(lineno, format!("{key}: {part:?} is not a number")))?;
        if !x.is_finite() {
            return Err(ModelFileError::at(
                lineno,
                format!("{key}: {part} is not finite"),
            ));
        }
        out[i] = x;
    }
    Ok(out)
}

/// Write a model in JPL's layout, with `comments` as leading `#` lines. Numbers are
/// written with the shortest representation that reads back to the same `f64`.
pub fn write_model_file(model: &CameraModel, comments: &[String]) -> String {
    let mut out = String::new();
    for comment in comments {
        for line in comment.lines() {
            let _ = writeln!(out, "# {line}");
        }
    }
    let model_line = match model.kind() {
        CameraKind::Cahv => "CAHV = perspective, linear".to_string(),
        CameraKind::Cahvor => "CAHVOR = perspective, distortion".to_string(),
        CameraKind::Cahvore {
            model_type: CahvoreType::Perspective,
            ..
        } => "CAHVORE1 = perspective".to_string(),
        CameraKind::Cahvore {
            model_type: CahvoreType::Fisheye,
            ..
        } => "CAHVORE2 = fisheye".to_string(),
        CameraKind::Cahvore {
            model_type: CahvoreType::General,
            linearity,
        } => format!("CAHVORE3,{linearity} = general"),
    };
    let _ = writeln!(out, "Model = {model_line}");
    if let Some([w, h]) = model.dimensions_px() {
        let _ = writeln!(out, "\nDimensions = {w} {h}");
    }
    out.push('\n');
    let v = model.vectors();
    let mut lines = vec![("C", v.c), ("A", v.a), ("H", v.h), ("V", v.v)];
    match model.kind() {
        CameraKind::Cahv => {}
        CameraKind::Cahvor => lines.extend([("O", v.o), ("R", v.r)]),
        CameraKind::Cahvore { .. } => lines.extend([("O", v.o), ("R", v.r), ("E", v.e)]),
    }
    for (key, x) in lines {
        let _ = writeln!(out, "{key} = {} {} {}", x[0], x[1], x[2]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const HAZCAM: &str = "# Opportunity front hazcam left\nModel = CAHVORE3,0.37 = general\n\nDimensions = 1024 1024\n\nC = 0.609331 -0.041064 -0.233849\nA = 0.703447 -0.005161 0.710729\nH = 351.362 452.204 353.494\nV = 35.8065 -1.75143 682.705\nO = 0.704402 -0.006062 0.709775\nR = 3e-06 -0.012015 -0.007525\nE = 0.001442 0.001522 0.000483\n\nS =\n 1 2 3\nHs = 455\n";

    #[test]
    fn reads_a_jpl_cahvore_file_and_ignores_the_trailing_sections() {
        let file = parse_model_file(HAZCAM).expect("valid file");
        assert_eq!(
            file.model.kind(),
            CameraKind::Cahvore {
                model_type: CahvoreType::General,
                linearity: 0.37
            }
        );
        assert_eq!(file.model.dimensions_px(), Some([1024, 1024]));
        assert_eq!(
            file.model.vectors().h,
            Vector3::new(351.362, 452.204, 353.494)
        );
        assert_eq!(
            file.comments,
            vec!["Opportunity front hazcam left".to_string()]
        );
    }

    #[test]
    fn reads_the_vision_workbench_plain_variant() {
        let text = "CAHVOR\nC = 0.442604 -0.0611635 -1.25106\nA = 0.93995 -0.338133 0.0464979\nH = 884.72 981.763 24.1472\nV = 418.579 -152.039 1245.75\nO = 0.946551 -0.315595 0.0666419\nR = 0.00096 -0.002183 0.018547\n";
        let file = parse_model_file(text).expect("valid file");
        assert_eq!(file.model.kind(), CameraKind::Cahvor);
        assert_eq!(file.model.dimensions_px(), None);
        assert_eq!(file.comments, vec!["CAHVOR".to_string()]);
    }

    #[test]
    fn write_then_read_returns_the_same_model() {
        let file = parse_model_file(HAZCAM).expect("valid file");
        let text = write_model_file(&file.model, &["a comment".to_string()]);
        let again = parse_model_file(&text).expect("round trip");
        assert_eq!(again.model, file.model);
        assert_eq!(again.comments, vec!["a comment".to_string()]);
    }

    fn error_line(text: &str) -> (usize, String) {
        let err = parse_model_file(text).expect_err("must be rejected");
        (err.line, err.message)
    }

    #[test]
    fn malformed_files_name_the_offending_line() {
        let bad_number = HAZCAM.replace("H = 351.362", "H = 351.x62");
        assert_eq!(error_line(&bad_number).0, 8);
        let short = HAZCAM.replace("V = 35.8065 -1.75143 682.705", "V = 35.8065 -1.75143");
        let (line, msg) = error_line(&short);
        assert_eq!(line, 9);
        assert!(msg.contains("3 numbers"), "{msg}");
        let unknown = HAZCAM.replace("Model = CAHVORE3,0.37", "Model = CAHVXYZ");
        assert_eq!(error_line(&unknown).0, 2);
        let no_l = HAZCAM.replace("CAHVORE3,0.37", "CAHVORE3");
        assert_eq!(error_line(&no_l).0, 2);
        let dup = HAZCAM.replace("A = 0.703447", "C = 0.703447");
        let (line, msg) = error_line(&dup);
        assert_eq!(line, 7);
        assert!(msg.contains("duplicate"), "{msg}");
        let missing = HAZCAM.replace("A = 0.703447 -0.005161 0.710729\n", "");
        let (_, msg) = error_line(&missing);
        assert!(msg.contains("missing A"), "{msg}");
        let nan = HAZCAM.replace("C = 0.609331", "C = NaN");
        assert_eq!(error_line(&nan).0, 6);
        let junk = HAZCAM.replace("E = 0.001442", "Q = 0.001442");
        assert_eq!(error_line(&junk).0, 12);
        // A degenerate vector is named on its own line (H parallel to A: H is line 8).
        let parallel = HAZCAM.replace(
            "H = 351.362 452.204 353.494",
            "H = 0.703447 -0.005161 0.710729",
        );
        let (line, msg) = error_line(&parallel);
        assert_eq!(line, 8, "{msg}");
        assert!(msg.contains("parallel"), "{msg}");
        // A non-unit A is used as given, as cmod does (with a warning).
        let not_unit = HAZCAM.replace("A = 0.703447", "A = 0.903447");
        let m = parse_model_file(&not_unit)
            .expect("a non-unit A loads")
            .model;
        assert_eq!(m.vectors().a.x, 0.903447);
        assert_eq!(m.unit_warnings().len(), 1);
        let no_eq = HAZCAM.replace("Dimensions = 1024 1024", "Dimensions 1024 1024");
        assert_eq!(error_line(&no_eq).0, 4);
    }
}
