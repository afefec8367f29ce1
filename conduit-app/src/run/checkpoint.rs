//! Checkpoints: the whole state of a run (scene, outputs so far, every model's populations,
//! coupling and particles) in one file, so that `conduit resume FILE` continues bit for bit.
//!
//! Layout: the magic line, a little-endian u64 length, that many bytes of JSON (floats written
//! with shortest round-trip digits and read back exactly), then each model's populations as raw
//! little-endian f64.

use std::collections::BTreeSet;
use std::io::{Read, Write};
use std::path::Path;

use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};

use super::{Outcome, Phases, Run};
use crate::scene::Scene;

const MAGIC: &[u8] = b"LBM-RS CONDUIT CHECKPOINT 1\n";

/// File name of the checkpoint at `step`.
pub fn file_name(step: u64) -> String {
    format!("checkpoint_{step:010}.ckpt")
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
    outcome: Outcome,
    phases: Phases,
    models: Vec<ModelState>,
}

/// Writes the state of `run` to `path` (through a temporary file, so a crash leaves no torn
/// checkpoint).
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
        outcome: run.outcome.clone(),
        phases: run.outcome.phases,
        models,
    };
    let json = serde_json::to_vec(&header)?;
    let tmp = path.with_extension("ckpt.partial");
    {
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(&tmp)
                .with_context(|| format!("cannot write {}", tmp.display()))?,
        );
        w.write_all(MAGIC)?;
        w.write_all(&(json.len() as u64).to_le_bytes())?;
        w.write_all(&json)?;
        for m in &run.models {
            for v in m.fluid.populations() {
                w.write_all(&v.to_le_bytes())?;
            }
        }
        w.flush()?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Reads a checkpoint and rebuilds the run at its step.
pub fn read(path: &Path) -> Result<Run> {
    let mut r = std::io::BufReader::new(
        std::fs::File::open(path)
            .with_context(|| format!("cannot open the checkpoint {}", path.display()))?,
    );
    let mut magic = vec![0u8; MAGIC.len()];
    r.read_exact(&mut magic)
        .with_context(|| format!("{} is not a conduit checkpoint", path.display()))?;
    if magic != MAGIC {
        bail!(
            "{} is not a conduit checkpoint (bad header)",
            path.display()
        );
    }
    let mut len = [0u8; 8];
    r.read_exact(&mut len)?;
    let len = u64::from_le_bytes(len) as usize;
    ensure!(
        len < 1 << 32,
        "{}: corrupt checkpoint header",
        path.display()
    );
    let mut json = vec![0u8; len];
    r.read_exact(&mut json)
        .with_context(|| format!("{}: truncated checkpoint", path.display()))?;
    let header: Header = serde_json::from_slice(&json)
        .with_context(|| format!("{}: corrupt checkpoint header", path.display()))?;
    let mut run = Run::new(header.scene)?;
    ensure!(
        run.models.len() == header.models.len(),
        "{}: the checkpoint holds {} models, its scene {}",
        path.display(),
        header.models.len(),
        run.models.len()
    );
    for (model, state) in run.models.iter_mut().zip(header.models) {
        let mut bytes = vec![0u8; state.populations * 8];
        r.read_exact(&mut bytes)
            .with_context(|| format!("{}: truncated checkpoint", path.display()))?;
        let values: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        model.fluid.restore(&values, state.time, state.coupling)?;
        if let (Some(p), Some(s)) = (model.particles.as_mut(), state.particles) {
            p.restore(s)?;
        }
        model.contacts = state.contacts.into_iter().collect::<BTreeSet<_>>();
    }
    run.outcome = header.outcome;
    // Phase times before the restart; this process adds its own.
    run.base = Phases {
        output: 0.0,
        ..header.phases
    };
    run.outcome.phases.output = header.phases.output;
    Ok(run)
}
