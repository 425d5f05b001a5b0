//! The README's table of settings against the settings table
//! (`icpreview::settings::table`): every flag the program takes is documented with
//! its scene-file key and default, and nothing documented is gone.

use icpreview::settings::table::{self, Value};
use std::collections::BTreeSet;

/// The code spans of a Markdown table cell: "`--min-px P`, `--max-px P`" gives
/// ["--min-px P", "--max-px P"].
fn spans(cell: &str) -> Vec<String> {
    cell.split('`').skip(1).step_by(2).map(|s| s.replace("\\|", "|")).collect()
}

/// A default as the README writes it, in the settings table's terms.
fn parse_default(text: &str) -> Value {
    let t = text.trim().trim_matches('`').replace(' ', "");
    match t.as_str() {
        "on" | "true" => Value::Bool(true),
        "off" | "false" => Value::Bool(false),
        _ => match (t.parse::<u64>(), t.parse::<f64>()) {
            (Ok(n), _) => Value::Int(n),
            (_, Ok(x)) => Value::Real(x),
            _ => Value::Name(Box::leak(t.into_boxed_str())),
        },
    }
}

/// Whether the README's default `doc` says the table's `v` (Ward's a, absent under
/// the default weighting, is documented by its own default).
fn same(doc: Value, v: Value, key: &str) -> bool {
    match (doc, v) {
        (Value::Int(n), Value::Real(x)) => n as f64 == x,
        (Value::Real(d), Value::Real(x)) => (d - x).abs() <= 1e-6 * x.abs(),
        (Value::Name(a), Value::Name(b)) => a == b,
        (Value::Real(a), Value::Absent) => key == "ic.accuracy" && a == 0.6,
        (d, v) => d == v,
    }
}

#[test]
fn the_readmes_settings_table_is_the_programs() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let start = readme.find("| flag | scene-file key | default |").expect("the README's settings table");
    let mut documented = BTreeSet::new();
    for row in readme[start..].lines().skip(2).take_while(|l| l.starts_with('|')) {
        // Split on the cell bars, not on an escaped `\|` inside a flag's values.
        let cells: Vec<&str> = row.split(" | ").collect();
        let (flags, keys, defaults) = (spans(cells[0]), spans(cells[1]), cells[2].split(','));
        assert_eq!(flags.len(), keys.len(), "{row}");
        for ((flag, key), default) in flags.iter().zip(&keys).zip(defaults) {
            let e = table::setting(key);
            let name = flag.split_whitespace().next().unwrap();
            assert_eq!(e.flag_name(), Some(name), "{key}: the README says {name}");
            let doc = parse_default(default);
            assert!(same(doc, e.default, key), "{key}: the README's default {doc:?}, the program's {:?}", e.default);
            documented.insert(name.to_string());
        }
    }
    let flags: BTreeSet<String> = table::ALL.iter().filter_map(|e| e.flag_name()).map(String::from).collect();
    assert_eq!(documented, flags, "every flag documented, and no other");
}
