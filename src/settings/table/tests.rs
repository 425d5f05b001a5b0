//! The settings table against what it describes: the structs' defaults, clap's
//! flags, the scene file's keys, validation and the cache file's key. Each test
//! walks every entry, so a new setting is checked as soon as it is declared.

use super::*;
use crate::irradiance::Weighting;
use crate::settings::{Field, IntegratorKind};
use clap::{Args, FromArgMatches};
use std::collections::BTreeSet;

/// Settings under which every part runs: the photon integrator with the cache on,
/// and Ward's weighting where the entry is Ward's a.
fn running(e: &Setting) -> RenderSettings {
    let mut s = RenderSettings { integrator: IntegratorKind::Photon, ..RenderSettings::default() };
    s.ic.enabled = true;
    if e.key == "ic.accuracy" {
        s.ic.weighting = Weighting::Ward { a: Weighting::DEFAULT_A };
    }
    s
}

/// An accepted value of type `ty` other than `v`.
fn other(ty: Ty, v: Value) -> Value {
    match (ty, v) {
        (Ty::Bool, Value::Bool(b)) => Value::Bool(!b),
        (Ty::Int { hi, .. }, Value::Int(n)) => Value::Int(if n < hi { n + 1 } else { n - 1 }),
        // Computed in f32, the settings' precision, so the value reads back exactly.
        (Ty::Real { hi, .. }, Value::Real(0.0)) => Value::Real(f64::from(1e-3f32).min(hi)),
        (Ty::Real { hi, .. }, Value::Real(x)) => Value::Real(f64::from(x as f32 * 1.25).min(hi)),
        (Ty::Choice(names), Value::Name(s)) => Value::Name(names.iter().find(|n| **n != s).expect("two names")),
        (ty, v) => panic!("no other value for {ty:?} {v:?}"),
    }
}

/// `s` read back from a scene file's `[render]` table that sets `key = v` over it.
fn with_file_value(s: &RenderSettings, key: &str, v: Value) -> RenderSettings {
    let mut text = toml::to_string(s).unwrap();
    // Dotted keys and tables may not define the same table twice: drop the line of
    // `key` from its table and set it after the tables, in full.
    let (table, leaf) = key.rsplit_once('.').map_or(("", key), |(t, l)| (t, l));
    let mut out = String::new();
    let mut current = "";
    for line in text.lines() {
        if let Some(t) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            current = t;
        }
        let line_key = line.split('=').next().map(str::trim).unwrap_or("");
        // A weighting's K or a goes with it: the new one takes its default.
        let parameter = key == "ic.weighting" && (line_key == "k" || line_key == "accuracy");
        if current == table && (line_key == leaf || parameter) {
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    if table.is_empty() {
        out = format!("{leaf} = {v}\n{out}");
    } else {
        out = out.replace(&format!("[{table}]\n"), &format!("[{table}]\n{leaf} = {v}\n"));
    }
    text = out;
    toml::from_str(&text).unwrap_or_else(|e| panic!("{key} = {v}: {e}\n{text}"))
}

/// Overrides parsed from `args` as the commands parse them.
fn parse(args: &[&str]) -> Result<Overrides, clap::Error> {
    let m = Overrides::augment_args(clap::Command::new("t").no_binary_name(true)).try_get_matches_from(args)?;
    Overrides::from_arg_matches(&m)
}

#[test]
fn the_defaults_are_the_structs_and_accepted() {
    for e in ALL {
        assert_eq!((e.get)(&RenderSettings::default()), e.default, "{}", e.key);
        assert_eq!(e.ty.reject(e.default), None, "{}", e.key);
    }
    let keys: BTreeSet<_> = ALL.iter().map(|e| e.key).collect();
    assert_eq!(keys.len(), ALL.len(), "each key once");
}

#[test]
fn the_panels_slider_ranges_lie_inside_the_accepted_ranges() {
    for e in ALL {
        let Some((lo, hi)) = e.widget.and_then(|w| w.slider) else { continue };
        for x in [lo, hi] {
            let v = if matches!(e.ty, Ty::Int { .. }) { Value::Int(x as u64) } else { Value::Real(x) };
            assert_eq!(e.ty.reject(v), None, "{}: slider end {x}", e.key);
        }
    }
}

#[test]
fn the_table_names_every_flag_of_the_overrides_and_no_other() {
    let cmd = Overrides::augment_args(clap::Command::new("t"));
    let clap_flags: BTreeSet<String> =
        cmd.get_arguments().filter_map(|a| a.get_long()).map(|l| format!("--{l}")).collect();
    let table_flags: BTreeSet<String> = ALL.iter().filter_map(|e| e.flag_name()).map(String::from).collect();
    assert_eq!(clap_flags, table_flags);
}

#[test]
fn each_flag_sets_its_setting_and_only_says_it_was_given() {
    for e in ALL {
        let Some(flag) = e.flag else { continue };
        let mut s = running(e);
        let want = other(e.ty, (e.get)(&s));
        let text = match want {
            Value::Bool(b) => (if b { "on" } else { "off" }).to_string(),
            Value::Name(n) => n.to_string(),
            v => v.to_string(),
        };
        // Switches take on/off; plain booleans true/false.
        let o = parse(&[flag.name, &text]).or_else(|_| parse(&[flag.name, &want.to_string()])).unwrap();
        for f in ALL.iter().filter_map(|f| f.flag) {
            assert_eq!((f.value)(&o).is_some(), f.name == flag.name, "{} given for {}", f.name, flag.name);
        }
        o.apply(&mut s).unwrap_or_else(|err| panic!("{} {text}: {err}", flag.name));
        assert_eq!((e.get)(&s), want, "{} {text}", flag.name);
    }
}

#[test]
fn the_scene_files_keys_are_the_tables() {
    let flat = |s: &RenderSettings| {
        fn walk(prefix: &str, t: &toml::Table, out: &mut BTreeSet<String>) {
            for (k, v) in t {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match v {
                    toml::Value::Table(t) => walk(&key, t, out),
                    _ => _ = out.insert(key),
                }
            }
        }
        let mut out = BTreeSet::new();
        walk("", &toml::from_str(&toml::to_string(s).unwrap()).unwrap(), &mut out);
        out
    };
    let taken = |s: &RenderSettings| -> BTreeSet<String> {
        ALL.iter().filter(|e| (e.get)(s) != Value::Absent).map(|e| e.key.to_string()).collect()
    };
    let tl = RenderSettings::default();
    let ward = running(setting("ic.accuracy"));
    assert_eq!(flat(&tl), taken(&tl));
    assert_eq!(flat(&ward), taken(&ward));
    // Each key reads into its setting.
    for e in ALL {
        let s = running(e);
        let want = other(e.ty, (e.get)(&s));
        assert_eq!((e.get)(&with_file_value(&s, e.key, want)), want, "{}", e.key);
    }
}

#[test]
fn values_out_of_range_are_refused_naming_their_setting() {
    for e in ALL {
        let bad: Vec<Value> = match e.ty {
            Ty::Int { lo, hi } => {
                let above = (hi < u32::MAX as u64).then(|| Value::Int(hi + 1));
                above.into_iter().chain((lo > 0).then(|| Value::Int(lo - 1))).collect()
            }
            Ty::Real { lo, hi, lo_open } => {
                let below = if lo_open {
                    lo
                } else if lo > 0.0 {
                    lo * 0.5
                } else {
                    lo - lo.abs() - 1.0
                };
                vec![Value::Real(hi * 2.0), Value::Real(below)]
            }
            Ty::Bool | Ty::Choice(_) => continue,
        };
        for v in bad {
            let s = with_file_value(&running(e), e.key, v);
            let err = s.validate().unwrap_err();
            assert_eq!(err.field, Field(e), "{} = {v}: {err}", e.key);
        }
    }
}

/// What a live edit rebuilds and what the cache file's key holds say the same: a
/// change that clears the records changes the key (a file made before it is
/// refused), and a change that keeps them does not. The seed is the one exception:
/// it rebuilds the photon maps live, for new noise, but records made with another
/// seed are equally valid.
#[test]
fn the_cache_key_holds_exactly_what_the_records_depend_on() {
    for e in ALL.iter().filter(|e| e.key != "seed") {
        let mut old = running(e);
        // A gather that reads the global map, so every photon setting is used.
        old.gather_radiance = crate::photon::gather::GatherRadiance::Map;
        let new = with_file_value(&old, e.key, other(e.ty, (e.get)(&old)));
        let rebuild = e.rebuild(&old, &new);
        let gather_changed = gather_key(&old) != gather_key(&new);
        let photons_changed = old.photon_pass() != new.photon_pass();
        match rebuild {
            Rebuild::Photons => assert!(photons_changed && !gather_changed, "{}", e.key),
            Rebuild::Relight | Rebuild::Records => assert!(gather_changed && !photons_changed, "{}", e.key),
            _ => assert!(!gather_changed && !photons_changed, "{} ({rebuild:?})", e.key),
        }
    }
    // Between weightings of the same radii, the records stay.
    let tl = running(setting("ic.k"));
    let ward = running(setting("ic.accuracy"));
    assert_eq!(setting("ic.weighting").rebuild(&tl, &ward), Rebuild::Reinterpolate);
    assert_eq!(gather_key(&tl), gather_key(&ward));
}

#[test]
fn each_setting_sets_what_it_gets() {
    for e in ALL {
        let mut s = running(e);
        let want = other(e.ty, (e.get)(&s));
        (e.set)(&mut s, want);
        assert_eq!((e.get)(&s), want, "{}", e.key);
    }
}
