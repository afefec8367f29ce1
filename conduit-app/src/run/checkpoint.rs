//! Checkpoints: the whole state of a run (scene, outputs so far, every model's populations,
//! coupling and particles) in one file, so that `conduit resume FILE` continues bit for bit.
//!
//! Layout (format version 2): the magic line `LBM-RS CONDUIT CHECKPOINT\n`, the format version
//! (u32), the number of sections (u32), then each section as its name (u16 length, UTF-8), its
//! payload length (u64), the CRC-32 of the payload (u32, `crc32fast`) and the payload. Section
//! `header` is JSON (floats in shortest round-trip digits, read back exactly) holding the scene and
//! a hash of it; `populations[k]` holds model k's populations as raw little-endian f64. All
//! integers are little-endian. Reading refuses, naming the file and the section: another format
//! version, a truncated or corrupt section (checksum), bytes after the last section, a scene
//! that does not match its hash or its grid, and non-finite or unhealthy restored populations.

use std::collections::BTreeSet;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};

use super::{HEALTH_MACH_LIMIT, Outcome, Phases, Run};
use crate::scene::Scene;

const MAGIC: &[u8] = b"LBM-RS CONDUIT CHECKPOINT\n";
/// The checkpoint format this program writes and reads.
pub const FORMAT_VERSION: u32 = 2;
const HEADER: &str = "header";
/// Longest section name accepted (guards a corrupt length).
const MAX_NAME: usize = 64;

/// File name of the checkpoint at `step`.
pub fn file_name(step: u64) -> String {
    format!("checkpoint_{step:010}.ckpt")
}

/// Whether `name` is a checkpoint file name of [`file_name`]'s form.
pub fn is_checkpoint_name(name: &str) -> bool {
    name.strip_prefix("checkpoint_")
        .and_then(|r| r.strip_suffix(".ckpt"))
        .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

#[derive(Serialize, Deserialize)]
struct ModelState {
    time: u64,
    populations: usize,
    coupling: Option<serde_json::Value>,
    particles: Option<serde_json::Value>,
    contacts: Vec<(usize, i64)>,
}

#[derive(Serialize, Deserialize)]
struct Header {
    scene: Scene,
    scene_hash: u32,
    outcome: Outcome,
    phases: Phases,
    models: Vec<ModelState>,
}

/// CRC-32 of the scene's JSON form: the identity of a scene inside a checkpoint.
pub fn scene_hash(scene: &Scene) -> u32 {
    crc32fast::hash(&serde_json::to_vec(scene).expect("a scene encodes as JSON"))
}

fn write_section(w: &mut impl Write, name: &str, payload: &[u8]) -> std::io::Result<()> {
    w.write_all(&(name.len() as u16).to_le_bytes())?;
    w.write_all(name.as_bytes())?;
    w.write_all(&(payload.len() as u64).to_le_bytes())?;
    w.write_all(&crc32fast::hash(payload).to_le_bytes())?;
    w.write_all(payload)
}

/// Writes the state of `run` to `path` (through a temporary file renamed into place, so a crash
/// or a full disk leaves no torn checkpoint).
pub fn write(run: &Run, path: &Path) -> Result<()> {
    let models = run
        .models
        .iter()
        .map(|m| ModelState {
            time: m.fluid.time(),
            populations: m.fluid.populations().len(),
            coupling: m.fluid.coupling_state(),
            particles: m.particles.as_ref().map(|p| p.save()),
            contacts: m.contacts.iter().copied().collect(),
        })
        .collect();
    let header = Header {
        scene: run.scene.clone(),
        scene_hash: scene_hash(&run.scene),
        outcome: run.outcome.clone(),
        phases: run.outcome.phases,
        models,
    };
    let json = serde_json::to_vec(&header)?;
    let tmp = path.with_extension("ckpt.partial");
    let result = (|| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        w.write_all(MAGIC)?;
        w.write_all(&FORMAT_VERSION.to_le_bytes())?;
        w.write_all(&(1 + run.models.len() as u32).to_le_bytes())?;
        write_section(&mut w, HEADER, &json)?;
        for (k, m) in run.models.iter().enumerate() {
            let bytes: Vec<u8> = m
                .fluid
                .populations()
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect();
            write_section(&mut w, &format!("populations[{k}]"), &bytes)?;
        }
        w.flush()?;
        w.get_ref().sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        bail!("cannot write the checkpoint {}: {e}", path.display());
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot write the checkpoint {}", path.display()))?;
    Ok(())
}

/// Removes all but the newest `keep` checkpoints in `dir`.
pub fn prune(dir: &Path, keep: usize) -> Result<()> {
    let mut found: Vec<PathBuf> = list(dir)?;
    found.sort();
    let excess = found.len().saturating_sub(keep);
    for old in &found[..excess] {
        std::fs::remove_file(old)
            .with_context(|| format!("cannot remove the old checkpoint {}", old.display()))?;
    }
    Ok(())
}

/// The checkpoint files in `dir`.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(found),
        Err(e) => bail!("cannot list {}: {e}", dir.display()),
    };
    for entry in entries.flatten() {
        if entry.file_name().to_str().is_some_and(is_checkpoint_name) {
            found.push(entry.path());
        }
    }
    Ok(found)
}

/// Reads one checkpoint file's sections, checking each checksum.
struct Reader<'a> {
    path: &'a Path,
    r: std::io::BufReader<std::fs::File>,
    left: u64,
}

impl Reader<'_> {
    fn exact(&mut self, n: u64, what: &str) -> Result<Vec<u8>> {
        ensure!(
            n <= self.left,
            "{}: truncated checkpoint: {what} needs {n} bytes, {} are left",
            self.path.display(),
            self.left
        );
        let mut buf = vec![0u8; n as usize];
        self.r
            .read_exact(&mut buf)
            .with_context(|| format!("{}: cannot read {what}", self.path.display()))?;
        self.left -= n;
        Ok(buf)
    }

    fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.exact(4, what)?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }

    fn section(&mut self, expected: &str) -> Result<Vec<u8>> {
        let what = format!("section '{expected}'");
        let len = self.exact(2, &what)?;
        let name_len = u16::from_le_bytes([len[0], len[1]]) as usize;
        ensure!(
            name_len <= MAX_NAME,
            "{}: corrupt checkpoint: {what} has a name of {name_len} bytes",
            self.path.display()
        );
        let name = self.exact(name_len as u64, &what)?;
        ensure!(
            name == expected.as_bytes(),
            "{}: corrupt checkpoint: found section '{}' where '{expected}' belongs",
            self.path.display(),
            crate::io::truncated(&String::from_utf8_lossy(&name), MAX_NAME)
        );
        let size = self.exact(8, &what)?;
        let size = u64::from_le_bytes(size.try_into().expect("8 bytes"));
        let crc = self.u32(&what)?;
        let payload = self.exact(size, &what)?;
        ensure!(
            crc32fast::hash(&payload) == crc,
            "{}: corrupt checkpoint: {what} fails its checksum (the file was changed or damaged)",
            self.path.display()
        );
        Ok(payload)
    }
}

/// Reads a checkpoint and rebuilds the run at its step.
pub fn read(path: &Path) -> Result<Run> {
    read_on(path, crate::ranks::Ranks::one())
}

/// Reads a checkpoint and rebuilds the run at its step on `ranks` (every rank reads the file;
/// a checkpoint holds the whole fields, whatever the number of ranks that wrote it). A file
/// that one rank cannot read stops every rank with that rank's reason.
pub fn read_on(path: &Path, ranks: crate::ranks::Ranks) -> Result<Run> {
    // Each rank reads and restores alone; the ranks agree before the first collective step.
    let mut run = ranks.agree(restore_on(path, ranks.clone()))?;
    let healthy = run
        .models
        .iter_mut()
        .enumerate()
        .try_for_each(|(k, model)| {
            model.fluid.health(HEALTH_MACH_LIMIT).map_err(|e| {
                anyhow::anyhow!(
                    "{}: section 'populations[{k}]': the restored fluid is not healthy: {}",
                    path.display(),
                    e.finding()
                )
            })
        });
    ranks.agree(healthy)?;
    Ok(run)
}

/// The run a checkpoint holds, restored on this rank without a collective step (health is
/// judged by [`read_on`]).
fn restore_on(path: &Path, ranks: crate::ranks::Ranks) -> Result<Run> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot open the checkpoint {}", path.display()))?;
    let size = file
        .metadata()
        .with_context(|| format!("cannot read {}", path.display()))?
        .len();
    let mut r = Reader {
        path,
        r: std::io::BufReader::new(file),
        left: size,
    };
    let magic = r
        .exact(MAGIC.len() as u64, "the header line")
        .with_context(|| format!("{} is not a conduit checkpoint", path.display()))?;
    if magic != MAGIC {
        bail!(
            "{} is not a conduit checkpoint of this program (bad header line; files of format version 1 cannot be resumed)",
            path.display()
        );
    }
    let version = r.u32("the format version")?;
    ensure!(
        version == FORMAT_VERSION,
        "{}: checkpoint format version {version}, this conduit reads version {FORMAT_VERSION}",
        path.display()
    );
    let sections = r.u32("the section count")?;
    let json = r.section(HEADER)?;
    let header: Header = serde_json::from_slice(&json)
        .with_context(|| format!("{}: corrupt checkpoint: section 'header'", path.display()))?;
    ensure!(
        scene_hash(&header.scene) == header.scene_hash,
        "{}: section 'header': the scene does not match its hash",
        path.display()
    );
    ensure!(
        sections as usize == 1 + header.models.len(),
        "{}: corrupt checkpoint: {sections} sections for {} models",
        path.display(),
        header.models.len()
    );
    let mut run = Run::on(header.scene, ranks)
        .with_context(|| format!("{}: section 'header': its scene", path.display()))?;
    ensure!(
        run.models.len() == header.models.len(),
        "{}: section 'header': {} models, its scene has {}",
        path.display(),
        header.models.len(),
        run.models.len()
    );
    for (k, (model, state)) in run.models.iter_mut().zip(header.models).enumerate() {
        let name = format!("populations[{k}]");
        let bytes = r.section(&name)?;
        ensure!(
            bytes.len() == state.populations * 8,
            "{}: section '{name}': {} bytes for {} populations",
            path.display(),
            bytes.len(),
            state.populations
        );
        let values: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            bail!(
                "{}: section '{name}': population {i} is not finite",
                path.display()
            );
        }
        model
            .fluid
            .restore(&values, state.time, state.coupling)
            .with_context(|| format!("{}: section '{name}'", path.display()))?;
        if let (Some(p), Some(s)) = (model.particles.as_mut(), state.particles) {
            p.restore(s)
                .with_context(|| format!("{}: section 'header': particles", path.display()))?;
        }
        model.contacts = state.contacts.into_iter().collect::<BTreeSet<_>>();
    }
    ensure!(
        r.left == 0,
        "{}: corrupt checkpoint: {} bytes after the last section",
        path.display(),
        r.left
    );
    run.outcome = header.outcome;
    // A checkpoint written on a signal records it; the resumed run has not been interrupted.
    run.outcome.interrupted = None;
    // Phase times before the restart; this process adds its own.
    run.base = Phases {
        output: 0.0,
        ..header.phases
    };
    run.outcome.phases.output = header.phases.output;
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoint_names_are_recognised() {
        assert!(is_checkpoint_name(&file_name(120)));
        assert!(!is_checkpoint_name("checkpoint_12.ckpt.partial"));
        assert!(!is_checkpoint_name("summary.json"));
    }
}
