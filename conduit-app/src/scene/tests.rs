//! The scene's parsing, defaults, derived lattice and refusals.

use super::*;

#[test]
fn default_scene_derives_the_papers_lattice() {
    let s = Scene::default();
    let d = s.derive().unwrap();
    assert_eq!((d.nx, d.ny), (1000, 50));
    assert!((d.dx - 1e-3).abs() < 1e-15);
    assert!(d.tau > 0.5 && d.tau < 0.501, "tau {}", d.tau);
    assert!((d.reynolds - 15_000.0).abs() < 1e-9);
    assert_eq!(s.particles.disk.len(), 6);
    for (k, c) in d.cells_per_radius.iter().enumerate() {
        assert!(*c >= 2.0, "disk {k}: {c} cells");
    }
}

/// The boundary layer of a disk at Re_p = U d / nu is about d / sqrt(Re_p) thick: for the
/// default sand disks (U = 0.48 m/s, the settling speed scale of the largest disk; d = 5-10
/// mm, water) 0.10-0.14 mm, a tenth of the 1 mm cell, so the resolved model is warned about;
/// a fluid 100 times more viscous spans 1.0-1.4 cells and is not.
#[test]
fn the_resolved_disks_unresolved_boundary_layer_is_reported_and_warned_about() {
    let d = Scene::default().derive().unwrap();
    assert_eq!(d.boundary_layer_cells.len(), 6);
    for c in &d.boundary_layer_cells {
        assert!((0.09..0.15).contains(c), "{c} cells");
    }
    let warned = |d: &Derived| d.warnings.iter().any(|w| w.contains("boundary layer"));
    assert!(warned(&d), "{:?}", d.warnings);
    let viscous = Scene::from_toml("[fluid]\nviscosity = 1e-4\n")
        .unwrap()
        .derive()
        .unwrap();
    assert!(viscous.boundary_layer_cells.iter().all(|c| *c > 1.0));
    assert!(!warned(&viscous));
    let explicit = Scene::from_toml("[particles]\nforce_models = [\"explicit\"]\n")
        .unwrap()
        .derive()
        .unwrap();
    assert!(!warned(&explicit));
}

#[test]
fn a_partial_scene_takes_defaults_and_unknown_keys_are_errors() {
    let s = Scene::from_toml("[lattice]\ncells_across = 60\n").unwrap();
    assert_eq!(s.lattice.cells_across, 60);
    assert_eq!(s.conduit, Scene::default().conduit);
    let e = Scene::from_toml("[lattice]\ncell_across = 60\n").unwrap_err();
    assert!(format!("{e:#}").contains("cell_across"), "{e:#}");
    let e = Scene::from_toml("[lattice]\noperator = \"mrt\"\n").unwrap_err();
    assert!(format!("{e:#}").contains("mrt"), "{e:#}");
}

#[test]
fn a_user_disk_list_replaces_the_default_one() {
    let s = Scene::from_toml("[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.004\n").unwrap();
    assert_eq!(s.particles.disk.len(), 1);
    let none = Scene::from_toml("[particles]\ndisk = []\n").unwrap();
    assert!(none.particles.disk.is_empty());
    none.derive().unwrap();
}

fn error_of(text: &str) -> String {
    match Scene::from_toml(text).and_then(|s| s.derive()) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn bad_values_name_their_key_and_range() {
    let cases = [
        ("[conduit]\nlength = -1.0\n", "conduit.length"),
        ("[conduit]\nheight = 0.0\n", "conduit.height"),
        ("[fluid]\nviscosity = 0.0\n", "fluid.viscosity"),
        (
            "[lattice]\nlattice_velocity = 0.2\n",
            "lattice.lattice_velocity",
        ),
        ("[lattice]\ncells_across = 4\n", "lattice.cells_across"),
        ("[run]\nduration = 0.0\n", "run.duration"),
        ("[particles]\nrestitution = 1.5\n", "particles.restitution"),
        (
            "[[particles.disk]]\nx = 0.5\ny = 0.002\nradius = 0.003\n",
            "particles.disk[0].y",
        ),
        (
            "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.001\n",
            "particles.disk[0].radius",
        ),
        (
            "[[particles.disk]]\nx = 0.001\ny = 0.025\nradius = 0.003\n",
            "particles.disk[0].x",
        ),
        (
            "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.004\n[[particles.disk]]\nx = 0.505\ny = 0.025\nradius = 0.004\n",
            "overlap",
        ),
        ("[particles]\nforce_models = []\n", "particles.force_models"),
        // tau <= 1/2 cannot be reached with a positive viscosity; a vanishing one is refused.
        ("[fluid]\nviscosity = -1e-6\n", "fluid.viscosity"),
    ];
    for (text, key) in cases {
        let e = error_of(text);
        assert!(e.contains(key), "{text:?}: {e}");
        assert!(
            e.contains("range") || e.contains("overlap") || e.contains("empty"),
            "{e}"
        );
    }
}

#[test]
fn mach_too_high_is_refused_with_the_limit() {
    let e = error_of("[lattice]\nlattice_velocity = 0.18\n");
    assert!(e.contains("Mach"), "{e}");
}

/// Every numeric leaf of the printed default scene, by its full key path
/// (`particles.disk[2].radius`).
fn numeric_keys(value: &toml::Value, path: &str, out: &mut Vec<String>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                numeric_keys(v, &p, out);
            }
        }
        toml::Value::Array(items) => {
            for (k, v) in items.iter().enumerate() {
                numeric_keys(v, &format!("{path}[{k}]"), out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push(path.to_string()),
        _ => {}
    }
}

/// The default scene with the value at `path` replaced.
fn with_value(path: &str, new: f64) -> String {
    fn slot<'a>(v: &'a mut toml::Value, path: &str) -> &'a mut toml::Value {
        let (head, rest) = match path.find(['.', '[']) {
            Some(0) if path.starts_with('[') => {
                let close = path.find(']').unwrap();
                let k: usize = path[1..close].parse().unwrap();
                let rest = path[close + 1..].trim_start_matches('.');
                let item = &mut v.as_array_mut().unwrap()[k];
                return if rest.is_empty() {
                    item
                } else {
                    slot(item, rest)
                };
            }
            Some(cut) => (&path[..cut], path[cut..].trim_start_matches('.')),
            None => (path, ""),
        };
        let next = v.get_mut(head).unwrap();
        if rest.is_empty() {
            next
        } else {
            slot(next, rest)
        }
    }
    let mut doc: toml::Value = toml::from_str(DEFAULT_SCENE).unwrap();
    *slot(&mut doc, path) = toml::Value::Float(new);
    toml::to_string(&doc).unwrap()
}

/// Issue 45: every numeric key of the printed default scene, set to NaN, +inf or -inf, is
/// refused by the checks a dry run makes, naming the key (`lattice.entropy_limit = inf` is the
/// one documented infinity: no limiter).
#[test]
fn every_numeric_key_refuses_nan_and_infinities_by_name() {
    let default: toml::Value = toml::from_str(DEFAULT_SCENE).unwrap();
    let mut keys = Vec::new();
    numeric_keys(&default, "", &mut keys);
    assert!(keys.len() > 40, "{} numeric keys: {keys:?}", keys.len());
    for key in &keys {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            if key == "lattice.entropy_limit" && bad == f64::INFINITY {
                assert!(Scene::from_toml(&with_value(key, bad)).is_ok());
                continue;
            }
            let e = match Scene::from_toml(&with_value(key, bad)) {
                Ok(_) => panic!("{key} = {bad} was accepted"),
                Err(e) => format!("{e:#}"),
            };
            assert!(e.contains(key.as_str()), "{key} = {bad}: {e}");
        }
    }
}

/// Issue 45: values that no physics allows are refused with the key, the range and its unit,
/// also where the scene does not use the key.
#[test]
fn values_no_physics_allows_are_refused_with_their_range() {
    for (text, key, range) in [
        (
            "[inlet]\nboundary_layer_thickness = nan\n",
            "inlet.boundary_layer_thickness",
            " m",
        ),
        (
            "[inlet]\nboundary_layer_thickness = -1.0\n",
            "inlet.boundary_layer_thickness",
            " m",
        ),
        (
            "[inlet]\nprofile = \"boundary-layer\"\nboundary_layer_thickness = 0.06\n",
            "inlet.boundary_layer_thickness",
            "conduit.height = 0.05] m",
        ),
        ("[fluid]\nviscosity = 1e300\n", "fluid.viscosity", "m^2/s"),
        (
            "[particles]\ndensity = 1e300\n",
            "particles.density",
            "kg/m^3",
        ),
        (
            "[particles]\ndensity = 1e300\ndisk = []\n",
            "particles.density",
            "kg/m^3",
        ),
        (
            "[inlet]\nexponent = 1e300\n",
            "inlet.exponent",
            "at most 100",
        ),
        (
            "[lattice]\ntrt_magic = 1e300\n",
            "lattice.trt_magic",
            "at most 10 (line 2)",
        ),
        ("[fluid]\ngravity = 1e300\n", "fluid.gravity", "m/s^2"),
        (
            "[run]\nfield_interval = 1e300\n",
            "run.field_interval",
            "steps",
        ),
    ] {
        let e = format!("{:#}", Scene::from_toml(text).unwrap_err());
        assert!(e.contains(key) && e.contains(range), "{text}: {e}");
        assert!(e.contains("line "), "{text}: {e}");
        // A huge value is written as a number, not 300 digits.
        assert!(e.len() < 400, "{text}: {e}");
    }
}
