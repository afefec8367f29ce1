//! Reading a scene file with the place of every key: errors name the line, the full key path
//! (`particles.disk[2].radius`) and the allowed range, type errors and missing keys included.
//!
//! The user's document is parsed once with spans (for the lines) and merged into the default
//! scene; the merged value is deserialised with the path of the failing key kept.

use std::collections::BTreeMap;

use anyhow::{Result, anyhow};

use super::{DEFAULT_SCENE, Scene};
use crate::io::truncated;

/// Longest line of user text quoted in an error message.
pub const QUOTE_LIMIT: usize = 200;

/// The line (1-based) at which each key of a user's scene is set, by full path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KeyLines(BTreeMap<String, usize>);

impl KeyLines {
    /// The line of `path`, or of its closest enclosing table or array entry the file sets.
    pub fn line_of(&self, path: &str) -> Option<usize> {
        let mut p = path;
        loop {
            if let Some(&l) = self.0.get(p) {
                return Some(l);
            }
            let cut = p.rfind(['.', '['])?;
            p = &p[..cut];
        }
    }

    /// Whether the file sets `path` itself (not only an enclosing table).
    pub fn sets(&self, path: &str) -> bool {
        self.0.contains_key(path)
    }

    fn collect(&mut self, text: &str, prefix: &str, table: &toml::de::DeTable<'_>) {
        for (key, value) in table {
            let path = if prefix.is_empty() {
                key.get_ref().to_string()
            } else {
                format!("{prefix}.{}", key.get_ref())
            };
            self.0.insert(path.clone(), line_at(text, key.span().start));
            self.collect_value(text, &path, value);
        }
    }

    fn collect_value(
        &mut self,
        text: &str,
        path: &str,
        value: &toml::Spanned<toml::de::DeValue<'_>>,
    ) {
        match value.get_ref() {
            toml::de::DeValue::Table(t) => self.collect(text, path, t),
            toml::de::DeValue::Array(items) => {
                for (k, item) in items.iter().enumerate() {
                    let entry = format!("{path}[{k}]");
                    self.0
                        .insert(entry.clone(), line_at(text, item.span().start));
                    self.collect_value(text, &entry, item);
                }
            }
            _ => {}
        }
    }
}

fn line_at(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Each line of a message cut to [`QUOTE_LIMIT`] characters (a parser quotes the offending line,
/// which in a one-line file is the whole file).
fn quote_lines(text: &str) -> String {
    text.lines()
        .map(|l| truncated(l, QUOTE_LIMIT))
        .collect::<Vec<_>>()
        .join("\n")
}

/// What a key accepts, for the message of a value of the wrong type.
pub fn allowed(path: &str) -> Option<&'static str> {
    // Disk entries share their rules: particles.disk[3].x -> particles.disk[].x.
    let generic: String = {
        let mut out = String::new();
        let mut skipping = false;
        for c in path.chars() {
            match c {
                '[' => {
                    skipping = true;
                    out.push('[');
                }
                ']' => {
                    skipping = false;
                    out.push(']');
                }
                _ if skipping => {}
                _ => out.push(c),
            }
        }
        out
    };
    Some(match generic.as_str() {
        "conduit.length" | "conduit.height" => "a finite number > 0 and at most 1000 (m)",
        "fluid.density" | "particles.density" => "a finite number > 0 and at most 1e5 (kg/m^3)",
        "fluid.viscosity" => "a finite number > 0 and at most 10 (m^2/s)",
        "fluid.gravity" => "a finite number >= 0 and at most 1000 (m/s^2)",
        "inlet.exponent" => "a finite number > 0 and at most 100",
        "inlet.max_velocity" => "a finite number > 0 and at most 1000 (m/s)",
        "inlet.boundary_layer_thickness" => "a number in (0, conduit.height] (m)",
        "inlet.ramp_time" => "a finite number >= 0 (s)",
        "inlet.profile" => "one of \"power-law\", \"boundary-layer\", \"uniform\", \"parabolic\"",
        "inlet.boundary" => "one of \"bounce-back\", \"zou-he\"",
        "outlet.boundary" => "one of \"zero-gradient\", \"pressure\"",
        "lattice.cells_across" => "a whole number in 8..=100000",
        "lattice.lattice_velocity" => "a number in (0, 0.1732) (Mach < 0.3)",
        "lattice.operator" => "one of \"bgk\", \"trt\", \"entropic\", \"kbc\"",
        "lattice.entropic_threshold" => "a finite number >= 0",
        "lattice.entropy_limit" => "a number > 0 (inf: no limiter)",
        "lattice.trt_magic" => "a finite number > 0 and at most 10",
        "lattice.streaming" => "one of \"auto\", \"two-lattice\", \"in-place\"",
        "run.duration" | "run.trajectory_interval" | "run.health_interval" => {
            "a finite number > 0 (s)"
        }
        "run.field_interval" => "a finite number >= 0 (s; 0: no fields)",
        "run.field_files" => "one of \"whole\", \"per-rank\"",
        "particles.force_models" => "a list of \"resolved\" and/or \"explicit\"",
        "particles.restitution" => "a number in [0, 1]",
        "particles.friction"
        | "particles.lift_coefficient"
        | "particles.added_mass_coefficient" => "a finite number >= 0 and at most 10",
        "particles.exchange" => "one of \"galilean-invariant\", \"ladd\"",
        "particles.release_time" => "a number in [0, run.duration] (s)",
        "particles.contact_gap_cells" => "a number in [0, 4] (cells)",
        "particles.seal_cells" => "a number in [0, 2] (cells)",
        "particles.lubrication_cutoff_cells" => "a number in (0, 4] (cells)",
        "particles.lubrication" | "particles.repulsion" => "true or false",
        "particles.hold" => "one of \"fixed\", \"carried\"",
        "particles.coupling" => "one of \"momentum-exchange\", \"immersed-boundary\"",
        "particles.immersed_inner_fluid" => "one of \"lagged\", \"integrated\", \"rigid\"",
        "particles.refill" => "one of \"equilibrium\", \"non-equilibrium\"",
        "particles.surface" => "one of \"interpolated\", \"halfway\", \"grad\"",
        "particles.lift_velocity" => "one of \"streamwise\", \"magnitude\"",
        "validity.max_density_deviation" | "validity.max_mach" => "a number in (0, 1]",
        "validity.max_particle_speed_ratio" => "a number in (0, 1e3]",
        "particles.drag_law" => "one of \"cylinder\", \"sphere\"",
        "particles.disk" => "an array of tables [[particles.disk]] with x, y and radius (m)",
        "particles.disk[].x" | "particles.disk[].y" | "particles.disk[].radius" => {
            "a finite number (m)"
        }
        "effects.rotation" | "effects.collisions" | "effects.lift" | "effects.added_mass"
        | "effects.gravity" => "true or false",
        _ => return None,
    })
}

/// Merges `user` into `base`: tables recursively, every other value replaces.
fn merge(base: &mut toml::Value, user: toml::Value) {
    match (base, user) {
        (toml::Value::Table(b), toml::Value::Table(u)) => {
            for (k, v) in u {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// `with line N` where the file sets `path` (or its table), else that the value is the default.
pub fn place(lines: &KeyLines, path: &str) -> String {
    match lines.line_of(path) {
        Some(l) if lines.sets(path) => format!("line {l}"),
        Some(l) => format!("line {l}, in its table"),
        None => "not set in the file: the default scene's value".into(),
    }
}

/// Parses a user's scene: keys it leaves out take the default scene's values; a user's disk
/// list replaces the default one. Errors name the line and the key.
pub fn parse(text: &str) -> Result<(Scene, KeyLines)> {
    let doc = toml::de::DeTable::parse(text).map_err(|e| {
        anyhow!(
            "the scene is not valid TOML: {}",
            quote_lines(&e.to_string())
        )
    })?;
    let mut lines = KeyLines::default();
    lines.collect(text, "", doc.get_ref());
    let user: toml::Value = toml::from_str(text).map_err(|e| {
        anyhow!(
            "the scene is not valid TOML: {}",
            quote_lines(&e.to_string())
        )
    })?;
    let mut full: toml::Value =
        toml::from_str(DEFAULT_SCENE).expect("the embedded default scene parses");
    if let Some(particles) = user.get("particles").and_then(|p| p.as_table())
        && particles.contains_key("disk")
        && let Some(t) = full.get_mut("particles").and_then(|p| p.as_table_mut())
    {
        t.remove("disk");
    }
    merge(&mut full, user);
    let scene: Scene = serde_path_to_error::deserialize(full).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.inner().to_string();
        // serde names a missing field or an unknown one in its message; the key is then one
        // level below the path.
        let field = |marker: &str| {
            inner
                .split(marker)
                .nth(1)
                .and_then(|rest| rest.split('`').next())
                .map(|f| {
                    if path == "." || path.is_empty() {
                        f.to_string()
                    } else {
                        format!("{path}.{f}")
                    }
                })
        };
        let (key, what) = if let Some(key) = field("missing field `") {
            (key.clone(), format!("{key} is missing"))
        } else if let Some(key) = field("unknown field `") {
            let expected = inner.split(", expected ").nth(1).unwrap_or("");
            (
                key.clone(),
                format!("{key} is not a scene key (allowed here: {expected})"),
            )
        } else {
            let inner = inner
                .replace("expected usize", "expected a whole number")
                .replace("expected f64", "expected a number");
            (path.clone(), format!("{path} = ?: {inner}"))
        };
        let range = allowed(&key)
            .map(|r| format!("; allowed: {r}"))
            .unwrap_or_default();
        anyhow!(
            "{} ({}){range}",
            truncated(&what, 4 * QUOTE_LIMIT),
            place(&lines, &key)
        )
    })?;
    Ok((scene, lines))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> String {
        format!("{:#}", parse(text).unwrap_err())
    }

    #[test]
    fn a_type_error_names_the_line_the_key_and_the_range() {
        let e = error("[lattice]\n\ncells_across = \"50\"\n");
        assert!(e.contains("lattice.cells_across"), "{e}");
        assert!(e.contains("line 3"), "{e}");
        assert!(e.contains("8..=100000"), "{e}");
    }

    #[test]
    fn a_disk_without_radius_names_the_disk() {
        let e = error(
            "[[particles.disk]]\nx = 0.5\ny = 0.02\nradius = 0.004\n[[particles.disk]]\nx = 0.6\ny = 0.02\n",
        );
        assert!(e.contains("particles.disk[1].radius is missing"), "{e}");
        assert!(e.contains("line 5"), "{e}");
    }

    #[test]
    fn an_unknown_key_is_named_with_its_line() {
        let e = error("[run]\nduraton = 1.0\n");
        assert!(e.contains("run.duraton") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn a_huge_line_is_not_echoed_whole() {
        let text = format!("x = [{}", "1,".repeat(1_000_000));
        let e = error(&text);
        assert!(e.len() < 2_000, "{} characters", e.len());
    }
}
