//! Reading glTF accessors: typed elements out of buffer views, with every offset,
//! stride and count checked against the bytes there are (the crate's own reader
//! slices without checks and asserts the element type).
//!
//! Owns: the bounds of an accessor in its view and of a view in its buffer, the
//! component types and their normalisation (glTF 2.0 §3.11), and sparse
//! substitution. Must not touch: what the elements mean (meshes decide).

use ::gltf::accessor::{Accessor, DataType, Dimensions};
use ::gltf::buffer::View;

/// The most elements an accessor without a buffer view (all zeros but for its
/// sparse values) may have: its count is not backed by any bytes.
const MAX_VIEWLESS_COUNT: usize = 1 << 21;

/// How an accessor is named in messages: `POSITION (accessor #3)`.
pub(super) fn label(what: &str, a: &Accessor) -> String {
    match a.name() {
        Some(n) => format!("{what} (accessor #{} '{n}')", a.index()),
        None => format!("{what} (accessor #{})", a.index()),
    }
}

/// The bytes of a buffer view, checked against its buffer.
pub(super) fn view_bytes<'b>(buffers: &'b [Vec<u8>], view: &View) -> Result<&'b [u8], String> {
    let data = buffers.get(view.buffer().index()).ok_or("its buffer was not loaded")?;
    let end = view.offset().checked_add(view.length());
    end.and_then(|end| data.get(view.offset()..end)).ok_or_else(|| {
        format!(
            "buffer view #{} (bytes {}..+{}) lies outside buffer #{} ({} bytes)",
            view.index(),
            view.offset(),
            view.length(),
            view.buffer().index(),
            data.len()
        )
    })
}

/// `count` elements of `size` bytes, `stride` apart from `offset` in `bytes`: the
/// slice they span, or an error saying how far it runs over.
fn span(bytes: &[u8], offset: usize, stride: usize, size: usize, count: usize) -> Result<(), String> {
    if count == 0 {
        return Ok(());
    }
    let end = (count - 1).checked_mul(stride).and_then(|x| x.checked_add(offset)).and_then(|x| x.checked_add(size));
    match end {
        Some(end) if end <= bytes.len() => Ok(()),
        _ => Err(format!(
            "{count} elements of {size} bytes, {stride} apart from byte {offset}, run past the {} bytes of its buffer view",
            bytes.len()
        )),
    }
}

/// One component at `b` (little-endian), as f64 (exact for every type).
fn component(t: DataType, b: &[u8]) -> f64 {
    match t {
        DataType::I8 => f64::from(b[0] as i8),
        DataType::U8 => f64::from(b[0]),
        DataType::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        DataType::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
        DataType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        DataType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    }
}

/// `count` elements of `n` components read from `bytes` (already checked by [`span`]).
fn read_elements(bytes: &[u8], t: DataType, n: usize, offset: usize, stride: usize, count: usize, out: &mut Vec<f64>) {
    for i in 0..count {
        let start = offset + i * stride;
        for c in 0..n {
            out.push(component(t, &bytes[start + c * t.size()..]));
        }
    }
}

/// The raw components of accessor `a` (`count · n` values, sparse values
/// substituted), checking that it has `n` components.
fn raw(buffers: &[Vec<u8>], a: &Accessor, n: usize) -> Result<Vec<f64>, String> {
    let dims = a.dimensions();
    if dims.multiplicity() != n {
        return Err(format!("is {dims:?}, not a {}", expected_dims(n)));
    }
    let (t, count, size) = (a.data_type(), a.count(), n * a.data_type().size());
    let mut out = Vec::new();
    match a.view() {
        Some(view) => {
            let bytes = view_bytes(buffers, &view)?;
            let stride = view.stride().unwrap_or(size);
            if stride < size {
                return Err(format!("its view's byteStride {stride} is less than its {size}-byte elements"));
            }
            span(bytes, a.offset(), stride, size, count)?;
            out.reserve(count * n);
            read_elements(bytes, t, n, a.offset(), stride, count, &mut out);
        }
        None if count <= MAX_VIEWLESS_COUNT => out.resize(count * n, 0.0),
        None => return Err(format!("has no buffer view and a count of {count}")),
    }
    if let Some(sparse) = a.sparse() {
        substitute(buffers, a, &sparse, n, &mut out)?;
    }
    Ok(out)
}

fn expected_dims(n: usize) -> &'static str {
    match n {
        1 => "SCALAR",
        2 => "VEC2",
        3 => "VEC3",
        _ => "VEC4",
    }
}

/// Replaces the elements a sparse accessor lists (glTF 2.0 §3.6.2.3).
fn substitute(
    buffers: &[Vec<u8>],
    a: &Accessor,
    sparse: &::gltf::accessor::sparse::Sparse,
    n: usize,
    out: &mut [f64],
) -> Result<(), String> {
    let k = sparse.count();
    let (idx, vals) = (sparse.indices(), sparse.values());
    let it = match idx.index_type() {
        ::gltf::accessor::sparse::IndexType::U8 => DataType::U8,
        ::gltf::accessor::sparse::IndexType::U16 => DataType::U16,
        ::gltf::accessor::sparse::IndexType::U32 => DataType::U32,
    };
    let ib = view_bytes(buffers, &idx.view()).map_err(|e| format!("sparse indices: {e}"))?;
    span(ib, idx.offset(), it.size(), it.size(), k).map_err(|e| format!("sparse indices: {e}"))?;
    let (t, size) = (a.data_type(), n * a.data_type().size());
    let vb = view_bytes(buffers, &vals.view()).map_err(|e| format!("sparse values: {e}"))?;
    span(vb, vals.offset(), size, size, k).map_err(|e| format!("sparse values: {e}"))?;
    let mut indices = Vec::with_capacity(k);
    read_elements(ib, it, 1, idx.offset(), it.size(), k, &mut indices);
    let mut values = Vec::with_capacity(k * n);
    read_elements(vb, t, n, vals.offset(), size, k, &mut values);
    for (j, &i) in indices.iter().enumerate() {
        let i = i as usize;
        if i >= a.count() {
            return Err(format!("sparse index {i} is beyond its {} elements", a.count()));
        }
        out[i * n..(i + 1) * n].copy_from_slice(&values[j * n..(j + 1) * n]);
    }
    Ok(())
}

/// The elements of a float attribute of `N` components (`VEC2`, `VEC3`): floats as
/// they are, normalised integers mapped to [0, 1] or [−1, 1] (glTF 2.0 §3.11),
/// other integers as their values.
pub(super) fn floats<const N: usize>(buffers: &[Vec<u8>], a: &Accessor) -> Result<Vec<[f32; N]>, String> {
    let raw = raw(buffers, a, N)?;
    let t = a.data_type();
    let scale = match (a.normalized(), t) {
        (true, DataType::I8) => Some(127.0),
        (true, DataType::U8) => Some(255.0),
        (true, DataType::I16) => Some(32767.0),
        (true, DataType::U16) => Some(65535.0),
        (true, _) => return Err(format!("is normalized, which a {t:?} component cannot be")),
        (false, _) => None,
    };
    let f = |x: f64| match scale {
        Some(s) => (x / s).max(-1.0) as f32,
        None => x as f32,
    };
    Ok(raw.chunks_exact(N).map(|c| std::array::from_fn(|k| f(c[k]))).collect())
}

/// The elements of an index accessor: `SCALAR` of unsigned bytes, shorts or ints.
pub(super) fn indices(buffers: &[Vec<u8>], a: &Accessor) -> Result<Vec<u32>, String> {
    if a.dimensions() != Dimensions::Scalar || !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32) {
        return Err(format!("is {:?} of {:?}: indices are a SCALAR of U8, U16 or U32", a.dimensions(), a.data_type()));
    }
    Ok(raw(buffers, a, 1)?.into_iter().map(|x| x as u32).collect())
}
