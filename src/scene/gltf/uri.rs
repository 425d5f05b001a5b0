//! Where a glTF file's buffers and images come from: base64 data URIs, files
//! beside the glTF file, or the `.glb`'s BIN chunk.
//!
//! Owns: resolving a URI (refused before anything is read where it is empty,
//! absolute, names a scheme other than `data:`, or leads outside the glTF file's
//! folder), decoding data URIs, and reading the buffers with their lengths checked.
//! Must not touch: what the bytes mean (accessors and images are read elsewhere).
//!
//! The check is lexical: `sub/../a.bin` stays inside the folder and is read,
//! `../a.bin` and `/etc/a.bin` are refused. A symbolic link placed inside the
//! folder is followed (it was put there by whoever assembled the folder).

use super::Ctx;
use crate::scene::SceneError;
use std::path::{Path, PathBuf};

/// What a URI names.
pub(super) enum Resolved {
    /// The bytes of a data URI and its media type (`image/png`), if it gives one.
    Data { mime: Option<String>, bytes: Vec<u8> },
    /// A file inside the glTF file's folder.
    File(PathBuf),
}

/// Resolves `uri` against `dir`, the glTF file's folder. Errors say why the URI is
/// refused (the caller names the buffer or image).
pub(super) fn resolve(dir: &Path, uri: &str) -> Result<Resolved, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, payload) = rest.split_once(',').ok_or("a data URI needs a ',' before its data")?;
        let Some(mime) = header.strip_suffix(";base64") else {
            return Err("only base64 data URIs (data:...;base64,...) are read".into());
        };
        let bytes = base64(payload).map_err(|e| format!("its base64 data is corrupt: {e}"))?;
        let mime = (!mime.is_empty()).then(|| mime.to_string());
        return Ok(Resolved::Data { mime, bytes });
    }
    if uri.is_empty() {
        return Err("the URI is empty".into());
    }
    if uri.contains(':') {
        return Err(format!(
            "'{uri}' is absolute or names a scheme: only paths relative to the glTF file's folder and data URIs are read"
        ));
    }
    let decoded = percent_decode(uri).map_err(|e| format!("'{uri}': {e}"))?;
    if decoded.starts_with('/') || decoded.contains('\\') || decoded.contains('\0') {
        return Err(format!("'{uri}' is an absolute path or holds '\\' or NUL: only relative paths are read"));
    }
    let mut parts: Vec<&str> = Vec::new();
    for part in decoded.split('/') {
        match part {
            "" | "." => {}
            ".." if parts.pop().is_some() => {}
            ".." => return Err(format!("'{uri}' leads outside the glTF file's folder")),
            p => parts.push(p),
        }
    }
    if parts.is_empty() {
        return Err(format!("'{uri}' names no file"));
    }
    Ok(Resolved::File(parts.iter().fold(dir.to_path_buf(), |p, part| p.join(part))))
}

/// Decodes base64 (the standard alphabet, `=` padding optional; `-` and `_` of the
/// URL-safe one accepted).
pub(super) fn base64(s: &str) -> Result<Vec<u8>, String> {
    let s = s.trim_end_matches('=');
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return Err(format!("byte {i} ({:?}) is not a base64 digit", c as char)),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if s.len() % 4 == 1 {
        return Err("it ends in the middle of a byte".into());
    }
    Ok(out)
}

/// Decodes `%XX` escapes; the result must be UTF-8.
fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
            let byte =
                hex.and_then(|h| u8::from_str_radix(h, 16).ok()).ok_or("a '%' not followed by two hex digits")?;
            out.push(byte);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "its %-escapes are not UTF-8".to_string())
}

/// How a buffer or image is named in messages: `buffer #1 'geometry'`.
pub(super) fn label(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} #{index} '{n}'"),
        None => format!("{kind} #{index}"),
    }
}

/// Reads a file a URI resolved to; errors name the file.
pub(super) fn read_file(file: &Path) -> Result<Vec<u8>, String> {
    if !file.is_file() {
        return Err(format!("'{}' not found", file.display()));
    }
    std::fs::read(file).map_err(|e| format!("cannot read '{}': {e}", file.display()))
}

/// Reads every buffer of the document: the BIN chunk (`blob`), data URIs and files
/// inside the glTF's folder, each at least as long as its `byteLength` (and cut to
/// it, so that views are checked against the declared length).
pub(super) fn load_buffers(cx: &Ctx, mut blob: Option<Vec<u8>>) -> Result<Vec<Vec<u8>>, SceneError> {
    let mut out = Vec::new();
    for buffer in cx.doc.buffers() {
        let name = label("buffer", buffer.index(), buffer.name());
        let err = |m: String| SceneError::file(cx.path, format!("{name}: {m}"));
        let mut data = match buffer.source() {
            ::gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                err("refers to the .glb's BIN chunk, which the file does not have (or an earlier buffer took)".into())
            })?,
            ::gltf::buffer::Source::Uri(uri) => match resolve(cx.dir, uri).map_err(err)? {
                Resolved::Data { bytes, .. } => bytes,
                Resolved::File(file) => read_file(&file).map_err(err)?,
            },
        };
        if data.len() < buffer.length() {
            return Err(err(format!("holds {} bytes, its byteLength says {}", data.len(), buffer.length())));
        }
        data.truncate(buffer.length());
        out.push(data);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_and_rejects_garbage() {
        assert_eq!(base64("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64("AAECAw==").unwrap(), [0, 1, 2, 3]);
        assert_eq!(base64("").unwrap(), b"");
        assert!(base64("aGV*bG8=").is_err());
        assert!(base64("aGVsb").is_err());
    }

    #[test]
    fn uris_outside_the_folder_are_refused_before_reading() {
        let dir = Path::new("/scenes/a");
        let file = |u: &str| match resolve(dir, u) {
            Ok(Resolved::File(p)) => Ok(p),
            Ok(Resolved::Data { .. }) => Err("data".to_string()),
            Err(e) => Err(e),
        };
        assert_eq!(file("b.bin").unwrap(), dir.join("b.bin"));
        assert_eq!(file("sub/../my%20b.bin").unwrap(), dir.join("my b.bin"));
        assert_eq!(file("./tex/c.png").unwrap(), dir.join("tex").join("c.png"));
        for bad in ["../b.bin", "sub/../../b.bin", "/etc/passwd", "%2Fetc/passwd", "C:\\x.bin", "file:///x", "", "."] {
            assert!(file(bad).is_err(), "{bad:?} should be refused");
        }
        assert!(file("..%2Fb.bin").unwrap_err().contains("outside"));
        match resolve(dir, "data:image/png;base64,AAEC").unwrap() {
            Resolved::Data { mime, bytes } => {
                assert_eq!(mime.as_deref(), Some("image/png"));
                assert_eq!(bytes, [0, 1, 2]);
            }
            Resolved::File(_) => panic!("a data URI"),
        }
        assert!(resolve(dir, "data:text/plain,hello").is_err());
    }
}
