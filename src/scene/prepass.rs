//! The line-by-line pass over OBJ and MTL text before tobj parses it.
//!
//! Owns: every check that needs a line number (tobj's errors carry none, and some
//! inputs make it panic), and the normalised text tobj is given. Must not touch:
//! building the scene.
//!
//! - Numbers are finite, face indices in range, MTL files present.
//! - Colours (`Kd Ke Ka Ks Tf`) have one number (grey, legal MTL: written out as
//!   three for tobj, which would panic on one) or three; two or four are errors.
//! - `newmtl` and `usemtl` name something, every `usemtl` names a material the MTL
//!   files define (a typo would silently give the default material), and every MTL
//!   defines at least one material.
//! - Tabs are whitespace: they are turned into spaces before tobj sees the text.
//! - Unknown OBJ statements are counted for one warning.
//! - The map statements tobj does not read (`norm`, `bump`, `map_Bump`, `disp`) are
//!   parsed here with their options and line numbers (so a bad map's error names its
//!   line) and left out of tobj's text: one map of each purpose per material, a
//!   file name, and only the options this renderer applies (`-bm` on bump maps,
//!   `-mm base gain` on displacement).

use super::SceneError;
use std::path::{Path, PathBuf};

/// What the OBJ pass found.
pub(crate) struct ObjPass {
    /// MTL files named by `mtllib`.
    pub mtls: Vec<PathBuf>,
    /// Each `usemtl`: (line, material name).
    pub usemtl: Vec<(usize, String)>,
    /// Warnings (unknown statements).
    pub warnings: Vec<String>,
}

/// What the MTL pass found.
pub(crate) struct MtlPass {
    /// The text for tobj (tabs made spaces, one-number colours written as three, map
    /// statements of [`MapLine`] blanked).
    pub text: String,
    /// The materials it defines.
    pub names: Vec<String>,
    /// The normal, bump and displacement map statements.
    pub maps: Vec<MapLine>,
}

/// What a map statement is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MapKind {
    /// `norm`: a tangent-space normal map.
    Normal,
    /// `bump`, `map_Bump`: a height bump map.
    Bump,
    /// `disp`: a displacement map.
    Displacement,
}

/// One map statement of an MTL file.
#[derive(Clone, Debug)]
pub(crate) struct MapLine {
    pub material: String,
    pub line: usize,
    /// The statement's keyword as written (for messages).
    pub key: String,
    pub kind: MapKind,
    /// The file name, as written (relative to the MTL file).
    pub file: String,
    /// `-bm` (bump) or the `-mm` gain (displacement); 1 by default.
    pub scale: f32,
    /// The `-mm` base (displacement); 0 by default.
    pub base: f32,
}

/// Parses a map statement's words after the keyword: options, then the file name.
fn map_line(path: &Path, line_no: usize, key: &str, kind: MapKind, rest: &[&str]) -> Result<MapLine, SceneError> {
    let err = |m: String| SceneError::line(path, line_no, format!("{key}: {m}"));
    let (mut scale, mut base, mut k) = (1.0, 0.0, 0);
    while k < rest.len() && rest[k].starts_with('-') && rest[k].len() > 1 {
        let (opt, args) = match (rest[k], kind) {
            ("-bm", MapKind::Bump) => ("-bm", 1),
            ("-mm", MapKind::Displacement) => ("-mm", 2),
            (o, _) => {
                let which = match kind {
                    MapKind::Normal => "no options",
                    MapKind::Bump => "only -bm SCALE",
                    MapKind::Displacement => "only -mm BASE GAIN",
                };
                return Err(err(format!("option '{o}' is not supported here ({key} takes {which})")));
            }
        };
        let v =
            parse_numbers(path, line_no, &rest[(k + 1).min(rest.len())..(k + 1 + args).min(rest.len())], args, opt)?;
        if opt == "-bm" {
            scale = v[0];
        } else {
            (base, scale) = (v[0], v[1]);
        }
        k += 1 + args;
    }
    if k >= rest.len() {
        return Err(err("needs a file name".into()));
    }
    Ok(MapLine {
        material: String::new(),
        line: line_no,
        key: key.into(),
        kind,
        file: rest[k..].join(" "),
        scale,
        base,
    })
}

/// OBJ statements of the format (Wavefront's specification, appendix B1) that are
/// not errors; tobj reads the first few and skips the rest.
const OBJ_KEYWORDS: &[&str] = &[
    "v",
    "vt",
    "vn",
    "vp",
    "f",
    "l",
    "p",
    "g",
    "o",
    "s",
    "mg",
    "mtllib",
    "usemtl",
    "maplib",
    "usemap",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "bevel",
    "c_interp",
    "d_interp",
    "lod",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "call",
    "csh",
];

/// The words of a line, comments removed.
fn words(raw: &str) -> Vec<&str> {
    let mut w = Vec::new();
    words_into(raw, &mut w);
    w
}

/// [`words`] into `w`, which keeps its allocation from line to line.
fn words_into<'a>(raw: &'a str, w: &mut Vec<&'a str>) {
    w.clear();
    w.extend(raw.split('#').next().unwrap_or("").split_whitespace());
}

/// The rest of a line after its keyword (a name may contain spaces), trimmed.
fn name_after<'a>(raw: &'a str, key: &str) -> &'a str {
    let line = raw.split('#').next().unwrap_or("").trim_start();
    line[key.len()..].trim()
}

pub(crate) fn parse_numbers(
    path: &Path,
    line_no: usize,
    words: &[&str],
    min: usize,
    what: &str,
) -> Result<Vec<f32>, SceneError> {
    check_numbers(path, line_no, words, min, what)?;
    // Checked: every word parses to a finite number.
    Ok(words.iter().map(|w| w.parse().unwrap_or(0.0)).collect())
}

/// Whether `words` are at least `min` numbers, all finite; the error names the line.
fn check_numbers(path: &Path, line_no: usize, words: &[&str], min: usize, what: &str) -> Result<(), SceneError> {
    if words.len() < min {
        return Err(SceneError::line(path, line_no, format!("{what} needs {min} numbers, found {}", words.len())));
    }
    for w in words {
        let x: f32 =
            w.parse().map_err(|_| SceneError::line(path, line_no, format!("{what}: cannot read '{w}' as a number")))?;
        if !x.is_finite() {
            return Err(SceneError::line(path, line_no, format!("{what}: '{w}' is not a finite number")));
        }
    }
    Ok(())
}

/// One face corner `v/vt/vn`: each index present must be in range.
fn check_corner(path: &Path, line_no: usize, corner: &str, counts: [i64; 3]) -> Result<(), SceneError> {
    let what = ["vertex", "texture coordinate", "normal"];
    for (k, idx) in corner.split('/').enumerate().take(3) {
        if idx.is_empty() && k > 0 {
            continue;
        }
        let j: i64 = idx
            .parse()
            .map_err(|_| SceneError::line(path, line_no, format!("face: cannot read '{corner}' as vertex indices")))?;
        let resolved = if j < 0 { counts[k] + j + 1 } else { j };
        if j == 0 || resolved < 1 || resolved > counts[k] {
            return Err(SceneError::line(
                path,
                line_no,
                format!("face: {} index {j} is out of range (1..={} defined so far)", what[k], counts[k]),
            ));
        }
    }
    Ok(())
}

/// OBJ text as tobj is given it: tabs made spaces (copied only where it has them).
pub(crate) fn untabbed(text: String) -> String {
    if text.contains('\t') { text.replace('\t', " ") } else { text }
}

/// The OBJ pass over [`untabbed`] text; `exists` says whether an MTL file is there.
/// It reads the text alone, so it can run beside tobj's parse of the same text.
pub(crate) fn obj(path: &Path, text: &str, exists: impl Fn(&Path) -> bool) -> Result<ObjPass, SceneError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut counts = [0i64; 3];
    let (mut mtls, mut usemtl) = (Vec::new(), Vec::new());
    let mut unknown: Vec<(usize, String)> = Vec::new();
    let mut w = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        words_into(raw, &mut w);
        let Some(&key) = w.first() else { continue };
        let rest = &w[1..];
        match key {
            "v" => {
                check_numbers(path, line_no, &rest[..rest.len().min(3)], 3, "vertex")?;
                counts[0] += 1;
            }
            "vt" => {
                check_numbers(path, line_no, &rest[..rest.len().min(2)], 1, "texture coordinate")?;
                counts[1] += 1;
            }
            "vn" => {
                check_numbers(path, line_no, rest, 3, "normal")?;
                counts[2] += 1;
            }
            "f" => {
                if rest.len() < 3 {
                    let msg = format!("a face needs at least 3 vertices, found {}", rest.len());
                    return Err(SceneError::line(path, line_no, msg));
                }
                for corner in rest {
                    check_corner(path, line_no, corner, counts)?;
                }
            }
            "mtllib" | "usemtl" if rest.is_empty() => {
                return Err(SceneError::line(path, line_no, format!("{key} needs a name")));
            }
            "mtllib" => {
                let mtl = dir.join(name_after(raw, key));
                if !exists(&mtl) {
                    let msg = format!("material library '{}' not found", mtl.display());
                    return Err(SceneError::line(path, line_no, msg));
                }
                mtls.push(mtl);
            }
            "usemtl" => usemtl.push((line_no, name_after(raw, key).to_string())),
            k if OBJ_KEYWORDS.contains(&k) => {}
            k => unknown.push((line_no, k.to_string())),
        }
    }
    if counts[0] == 0 {
        return Err(SceneError::file(path, "the OBJ file defines no vertices"));
    }
    let warnings = match unknown.first() {
        None => Vec::new(),
        Some((line, key)) => vec![format!(
            "{}: {} line(s) with unknown statements were skipped (the first: line {line}, '{key}')",
            path.display(),
            unknown.len()
        )],
    };
    Ok(ObjPass { mtls, usemtl, warnings })
}

/// The MTL pass.
pub(crate) fn mtl(path: &Path, text: &str) -> Result<MtlPass, SceneError> {
    let mut out = String::with_capacity(text.len() + 64);
    let mut names: Vec<String> = Vec::new();
    let mut maps: Vec<MapLine> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let w = words(raw);
        let mut line = raw.replace('\t', " ");
        if let Some(&key) = w.first() {
            let rest = &w[1..];
            match key {
                "newmtl" if rest.is_empty() => return Err(SceneError::line(path, line_no, "newmtl needs a name")),
                "newmtl" => names.push(name_after(raw, key).to_string()),
                "Kd" | "Ke" | "Ka" | "Ks" | "Tf" => {
                    let v = parse_numbers(path, line_no, rest, 1, key)?;
                    if v.len() != 1 && v.len() != 3 {
                        let msg = format!("{key} needs 1 number (grey) or 3 (r g b), found {}", v.len());
                        return Err(SceneError::line(path, line_no, msg));
                    }
                    if v.iter().any(|x| *x < 0.0) {
                        return Err(SceneError::line(path, line_no, format!("{key} must not be negative")));
                    }
                    if key == "Kd" && v.iter().any(|x| *x > 1.0) {
                        return Err(SceneError::line(path, line_no, "Kd (diffuse albedo) must be within [0, 1]"));
                    }
                    if v.len() == 1 {
                        line = format!("{key} {0} {0} {0}", rest[0]);
                    }
                }
                "Ni" => {
                    let v = parse_numbers(path, line_no, rest, 1, key)?;
                    if !(v[0] > 0.0) {
                        return Err(SceneError::line(path, line_no, "Ni (index of refraction) must be positive"));
                    }
                }
                "illum" if rest.first().and_then(|w| w.parse::<u8>().ok()).is_none() => {
                    return Err(SceneError::line(path, line_no, "illum needs an integer illumination model"));
                }
                "norm" | "bump" | "map_Bump" | "map_bump" | "disp" => {
                    let kind = match key {
                        "norm" => MapKind::Normal,
                        "disp" => MapKind::Displacement,
                        _ => MapKind::Bump,
                    };
                    let mut m = map_line(path, line_no, key, kind, rest)?;
                    let Some(material) = names.last() else {
                        return Err(SceneError::line(path, line_no, format!("{key} before any newmtl")));
                    };
                    let shading = |k: MapKind| k != MapKind::Displacement;
                    if let Some(prev) = maps
                        .iter()
                        .find(|p| &p.material == material && (p.kind == kind || shading(p.kind) && shading(kind)))
                    {
                        let msg = format!(
                            "{key}: material '{material}' already has a {} map (line {}); one normal or bump map \
                             and one displacement map per material",
                            prev.key, prev.line
                        );
                        return Err(SceneError::line(path, line_no, msg));
                    }
                    m.material = material.clone();
                    maps.push(m);
                    line = String::new();
                }
                _ => {}
            }
        }
        out.push_str(&line);
        out.push('\n');
    }
    if names.is_empty() {
        return Err(SceneError::file(path, "defines no materials (no newmtl line): is it an MTL file?"));
    }
    Ok(MtlPass { text: out, names, maps })
}

/// Every `usemtl` must name a material of the MTL files (`defined`).
pub(crate) fn check_usemtl(obj: &Path, usemtl: &[(usize, String)], defined: &[String]) -> Result<(), SceneError> {
    for (line, name) in usemtl {
        if !defined.iter().any(|d| d == name) {
            let known = if defined.is_empty() {
                "no MTL file is named by mtllib".to_string()
            } else {
                format!("defined: {}", defined.join(", "))
            };
            return Err(SceneError::line(obj, *line, format!("usemtl '{name}': no such material ({known})")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_number_colours_become_grey_and_two_are_errors() {
        let p = Path::new("m.mtl");
        let m = mtl(p, "newmtl a\nKd\t0.5\nKe 1 2 3\n").unwrap();
        assert_eq!(m.text, "newmtl a\nKd 0.5 0.5 0.5\nKe 1 2 3\n");
        assert_eq!(m.names, ["a"]);
        for bad in ["Kd 0.5 0.5", "Ke 18 13", "Ks 0.5 0.1 0.2 0.3"] {
            let e = mtl(p, &format!("newmtl a\n{bad}\n")).err().unwrap().to_string();
            assert!(e.contains("m.mtl:2:") && e.contains("1 number"), "{e}");
        }
        assert!(mtl(p, "").err().unwrap().to_string().contains("no materials"));
        assert!(mtl(p, "newmtl\n").err().unwrap().to_string().contains("m.mtl:1:"));
    }

    #[test]
    fn usemtl_must_name_a_material_and_unknown_statements_warn() {
        let p = Path::new("s.obj");
        let text = untabbed("v 0 0 0\nusemtl\twhite\nvv 1 2 3\nvv 4\n".into());
        assert!(!text.contains('\t'));
        let o = obj(p, &text, |_| true).unwrap();
        assert_eq!(o.usemtl, [(2, "white".to_string())]);
        assert!(o.warnings[0].contains("2 line(s)") && o.warnings[0].contains("line 3"), "{:?}", o.warnings);
        let e = check_usemtl(p, &[(7, "whiet".into())], &["white".into()]).unwrap_err().to_string();
        assert!(e.contains("s.obj:7:") && e.contains("whiet") && e.contains("white"), "{e}");
        assert!(obj(p, "v 0 0 0\nusemtl\n", |_| true).err().unwrap().to_string().contains("s.obj:2:"));
    }
}
