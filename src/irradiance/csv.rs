//! The record file (`--records FILE.csv`): every field of every record as CSV, read
//! back with errors that name the line.

use super::record::Record;
use glam::Vec3A;
use std::path::Path;

/// The CSV header of a record file (one record per following line).
pub const CSV_HEADER: &str = "px,py,pz,nx,ny,nz,er,eg,eb,\
grx_r,gry_r,grz_r,grx_g,gry_g,grz_g,grx_b,gry_b,grz_b,\
gtx_r,gty_r,gtz_r,gtx_g,gty_g,gtz_g,gtx_b,gty_b,gtz_b,r_i,radius,pixel_size,pass,radius2,axis_x,axis_y,axis_z,corral,corral_dist";

/// Fields per CSV line.
const CSV_FIELDS: usize = 37;

/// Writes records as CSV (header + one line each), atomically.
pub fn write_records_csv(path: &Path, records: &[Record]) -> crate::Result<()> {
    use std::fmt::Write;
    let mut s = String::with_capacity(64 + records.len() * 300);
    s.push_str(CSV_HEADER);
    s.push('\n');
    for r in records {
        let mut v: Vec<f32> = Vec::with_capacity(31);
        v.extend(r.p.to_array());
        v.extend(r.n.to_array());
        v.extend(r.e.to_array());
        for g in r.grad_r.iter().chain(&r.grad_t) {
            v.extend(g.to_array());
        }
        v.extend([r.r_i, r.radius, r.pixel_size]);
        for x in v {
            // `inf` for an unbounded R_i: Rust's float parser reads it back.
            let _ = write!(s, "{x},");
        }
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            r.pass, r.radius2, r.axis.x, r.axis.y, r.axis.z, r.corral, r.corral_dist
        );
    }
    crate::output::write_atomic(path, s.as_bytes())
}

/// Reads a record file written by [`write_records_csv`]; errors name the line.
pub fn read_records_csv(path: &Path) -> crate::Result<Vec<Record>> {
    use crate::Error;
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let at = |line: usize, msg: String| Error::Line { path: path.to_path_buf(), line, msg };
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h.trim() == CSV_HEADER => {}
        _ => return Err(at(1, format!("not a record file (expected the header `{CSV_HEADER}`)"))),
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let no = i + 2;
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != CSV_FIELDS {
            return Err(at(no, format!("expected {CSV_FIELDS} fields, found {}", f.len())));
        }
        let mut v = [0f32; 34];
        for (k, x) in f[..30].iter().chain(&f[31..35]).enumerate() {
            let k_field = if k < 30 { k + 1 } else { k + 2 };
            v[k] = x.trim().parse().map_err(|_| at(no, format!("field {k_field}: `{x}` is not a number")))?;
        }
        let pass: u8 = f[30].trim().parse().map_err(|_| at(no, format!("bad pass `{}`", f[30])))?;
        let corral: u32 = f[35].trim().parse().map_err(|_| at(no, format!("bad corral `{}`", f[35])))?;
        let corral_dist: f32 =
            f[36].trim().parse().map_err(|_| at(no, format!("field 37: `{}` is not a number", f[36])))?;
        let v3 = |k: usize| Vec3A::new(v[k], v[k + 1], v[k + 2]);
        out.push(Record {
            p: v3(0),
            n: v3(3),
            e: v3(6),
            grad_r: [v3(9), v3(12), v3(15)],
            grad_t: [v3(18), v3(21), v3(24)],
            r_i: v[27],
            radius: v[28],
            pixel_size: v[29],
            pass,
            radius2: v[30],
            axis: Vec3A::new(v[31], v[32], v[33]),
            corral,
            corral_dist,
        });
    }
    Ok(out)
}
