//! The output folder of a run: created and test-written before the first step, owned by one
//! run (its id in `.conduit-run`), and never mixed with another run's files.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use super::{Run, checkpoint};

/// The file that names the run an output folder belongs to.
pub const MANIFEST: &str = ".conduit-run";

/// Files a run writes at the top of its folder (besides checkpoints and `fields/`).
pub const OUTPUT_FILES: [&str; 6] = [
    "summary.json",
    "trajectories.csv",
    "collisions.csv",
    "forces.csv",
    "trajectories.png",
    MANIFEST,
];

/// The outputs of a run found in `out`: top-level files, checkpoints and field files.
pub fn outputs_in(out: &Path) -> Result<Vec<PathBuf>> {
    let mut found: Vec<PathBuf> = OUTPUT_FILES
        .iter()
        .map(|f| out.join(f))
        .filter(|p| p.exists())
        .collect();
    found.extend(checkpoint::list(out)?);
    let fields = out.join("fields");
    if let Ok(entries) = std::fs::read_dir(&fields) {
        for e in entries.flatten() {
            if e.path()
                .extension()
                .is_some_and(|x| ["vti", "pvti", "vtp", "pvd"].iter().any(|e| x == *e))
            {
                found.push(e.path());
            }
        }
    }
    found.sort();
    Ok(found)
}

/// The step of a field file `<model>_<step>.vti` (or `.pvti`, or a rank's piece
/// `<model>_<step>_p<rank>.vti`) or `<model>_disks_<step>.vtp`.
fn field_step(path: &Path) -> Option<u64> {
    let stem = path.file_stem()?.to_str()?;
    let mut parts = stem.rsplit('_');
    let last = parts.next()?;
    let is_piece = last
        .strip_prefix('p')
        .is_some_and(|rank| !rank.is_empty() && rank.bytes().all(|b| b.is_ascii_digit()));
    let step = if is_piece { parts.next()? } else { last };
    step.parse().ok()
}

/// Makes `out` ready for `run`: created, test-written, and holding no other run's outputs
/// (refused, or removed first with `overwrite`). A resumed run keeps its own folder; its field
/// files from after the checkpoint are removed (the run writes them again).
pub fn prepare(out: &Path, run: &Run, overwrite: bool, resumed_from: Option<&Path>) -> Result<()> {
    let shown = out.display();
    if let Err(e) = std::fs::create_dir_all(out) {
        bail!("--out {shown}: cannot create the folder: {e}");
    }
    let probe = out.join(".conduit-write-test");
    if let Err(e) = std::fs::write(&probe, b"conduit") {
        bail!("--out {shown}: the folder is not writable: {e}");
    }
    let _ = std::fs::remove_file(&probe);
    let id = &run.outcome().run_id;
    let owner = std::fs::read_to_string(out.join(MANIFEST)).ok();
    let ours = owner.as_deref().map(str::trim) == Some(id.as_str());
    let existing = outputs_in(out)?;
    if !existing.is_empty() && !ours {
        if !overwrite {
            let names: Vec<String> = existing
                .iter()
                .take(6)
                .map(|p| p.strip_prefix(out).unwrap_or(p).display().to_string())
                .collect();
            bail!(
                "--out {shown} holds the outputs of another run ({}{}): choose another folder, or pass --overwrite to remove them first",
                names.join(", "),
                if existing.len() > 6 { ", ..." } else { "" }
            );
        }
        for path in existing {
            if resumed_from.is_some_and(|r| same_file(r, &path)) {
                continue;
            }
            if let Err(e) = std::fs::remove_file(&path) {
                bail!("--overwrite: cannot remove {}: {e}", path.display());
            }
        }
    } else if ours {
        let now = run.outcome().steps;
        for path in existing {
            if path
                .extension()
                .is_some_and(|x| ["vti", "pvti", "vtp"].iter().any(|e| x == *e))
                && field_step(&path).is_some_and(|s| s > now)
            {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    if let Err(e) = std::fs::write(out.join(MANIFEST), format!("{id}\n")) {
        bail!("--out {shown}: cannot write {MANIFEST}: {e}");
    }
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_steps_are_read_from_the_names() {
        assert_eq!(
            field_step(Path::new("fields/resolved_00001200.vti")),
            Some(1200)
        );
        assert_eq!(
            field_step(Path::new("fields/resolved_disks_00000300.vtp")),
            Some(300)
        );
        assert_eq!(
            field_step(Path::new("fields/resolved_00000300.pvti")),
            Some(300)
        );
        assert_eq!(
            field_step(Path::new("fields/resolved_00000300_p12.vti")),
            Some(300)
        );
        assert_eq!(field_step(Path::new("fields/x.vti")), None);
        assert_eq!(field_step(Path::new("fields/x_p.vti")), None);
    }
}
