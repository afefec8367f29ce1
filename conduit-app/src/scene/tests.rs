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
