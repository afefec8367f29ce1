//! Scene fuzzing: mutations of the default scene (deleted, added and retyped keys, extreme and
//! non-finite numbers, broken syntax) never panic or abort. Each gives either a refusal that
//! names a key (or, for broken syntax, the line), or a scene that sets up and steps.

use conduit_app::refusal::key_in;
use conduit_app::run::Run;
use conduit_app::scene::{DEFAULT_SCENE, Scene};
use proptest::prelude::*;

/// Largest grid the fuzz test sets up and steps (larger valid scenes are only checked).
const STEPPED_CELLS: usize = 200_000;

/// Every leaf key of the default scene, as (table path, key) with disk entries indexed.
fn leaves() -> Vec<Vec<String>> {
    fn walk(prefix: &[String], v: &toml::Value, out: &mut Vec<Vec<String>>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let mut p = prefix.to_vec();
                    p.push(k.clone());
                    walk(&p, v, out);
                }
            }
            toml::Value::Array(items)
                if items.iter().all(|i| i.is_table()) && !items.is_empty() =>
            {
                for (k, item) in items.iter().enumerate() {
                    let mut p = prefix.to_vec();
                    p.push(k.to_string());
                    walk(&p, item, out);
                }
            }
            _ => out.push(prefix.to_vec()),
        }
    }
    let v: toml::Value = toml::from_str(DEFAULT_SCENE).unwrap();
    let mut out = Vec::new();
    walk(&[], &v, &mut out);
    out
}

/// The value at `path` (array entries by index).
fn slot<'a>(v: &'a mut toml::Value, path: &[String]) -> Option<&'a mut toml::Value> {
    let mut cur = v;
    for p in path {
        cur = match cur {
            toml::Value::Table(t) => t.get_mut(p)?,
            toml::Value::Array(a) => a.get_mut(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn extreme(k: u8) -> toml::Value {
    use toml::Value::*;
    match k % 14 {
        0 => Float(0.0),
        1 => Float(-1.0),
        2 => Float(1e300),
        3 => Float(-1e300),
        4 => Float(1e-300),
        5 => Float(f64::NAN),
        6 => Float(f64::INFINITY),
        7 => Float(f64::NEG_INFINITY),
        8 => Integer(i64::MAX),
        9 => Integer(i64::MIN),
        10 => Integer(0),
        11 => String("50".into()),
        12 => Boolean(true),
        _ => Array(vec![Integer(1)]),
    }
}

/// The default scene with one mutation.
fn mutated(kind: u8, pick: usize, k: u8, cut: usize) -> String {
    let paths = leaves();
    let path = &paths[pick % paths.len()];
    let mut v: toml::Value = toml::from_str(DEFAULT_SCENE).unwrap();
    match kind % 5 {
        // Delete a key.
        0 => {
            let (last, parent) = path.split_last().unwrap();
            if let Some(toml::Value::Table(t)) = slot(&mut v, parent) {
                t.remove(last);
            }
        }
        // Add an unknown key next to it.
        1 => {
            let parent = &path[..path.len() - 1];
            if let Some(toml::Value::Table(t)) = slot(&mut v, parent) {
                t.insert(format!("unknown_{k}"), toml::Value::Integer(k as i64));
            }
        }
        // Retype it or give it an extreme or non-finite number.
        2 | 3 => {
            if let Some(s) = slot(&mut v, path) {
                *s = extreme(k);
            }
        }
        // Break the syntax.
        _ => {
            let text = toml::to_string(&v).unwrap();
            let at = cut % text.len();
            let junk = ["=", "[", "\"", "]]", "\n[[", "x = ", "\u{0}"][k as usize % 7];
            return format!("{}{junk}{}", &text[..at], &text[at..]);
        }
    }
    // NaN and infinities are written as TOML's nan and inf.
    toml::to_string(&v).unwrap()
}

fn check(text: &str) -> Result<(), TestCaseError> {
    match Scene::from_toml(text) {
        Err(e) => {
            let m = format!("{e:#}");
            prop_assert!(
                key_in(&m).is_some() || m.contains("not valid TOML") && m.contains("line"),
                "a refusal must name the key or the line: {m}"
            );
        }
        Ok(scene) => {
            let d = scene.derive().expect("a parsed scene derives");
            if d.nx * d.ny <= STEPPED_CELLS {
                match Run::new(scene) {
                    Ok(mut run) => {
                        // A health failure is a valid outcome; a panic is not.
                        let _ = run.advance_monitored(3);
                    }
                    Err(e) => {
                        let m = format!("{e:#}");
                        prop_assert!(key_in(&m).is_some(), "set-up refusal names no key: {m}");
                    }
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]
    #[test]
    fn mutated_scenes_are_refused_with_a_key_or_run(kind in 0u8..5, pick in 0usize..1000, k in 0u8..255, cut in 0usize..100_000) {
        check(&mutated(kind, pick, k, cut))?;
    }
}

#[test]
fn every_leaf_key_of_the_default_scene_is_mutated_each_way() {
    // A deterministic sweep over every key and mutation, beside the random cases.
    let n = leaves().len();
    for pick in 0..n {
        for kind in 0..4 {
            for k in [1u8, 2, 5, 6, 8, 11] {
                check(&mutated(kind, pick, k, 0)).unwrap();
            }
        }
    }
}
