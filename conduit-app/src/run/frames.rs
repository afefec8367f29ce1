//! A run's field frames: every model's fields and disks at the current step, and the `.pvd`
//! series listing them (written whole by the first rank, or in pieces by every rank).

use super::*;

impl Run {
    /// Writes the fields and disks of every model at the current step into `out/fields`, and
    /// the models' `.pvd` series (on several ranks: every rank gathers; the first writes, or,
    /// with `run.field_files = "per-rank"`, every rank writes its piece of each field and the
    /// first the `.pvti` naming them). No rank waits on another here, so a rank whose writing
    /// fails does not hold up the rest; the caller agrees on the outcome.
    pub fn write_fields(&mut self, out: &Path) -> Result<()> {
        self.sync_fluids();
        let per_rank = self.scene.run.field_files == FieldFiles::PerRank;
        let root = self.ranks.is_root();
        if !root && !per_rank {
            return Ok(());
        }
        let dir = out.join("fields");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        for (m, model) in self.models.iter().enumerate() {
            let disks = model.particles.as_ref().map_or(&[][..], |p| p.disks());
            let name = &self.outcome.models[m];
            let frame = output::Frame {
                resolved: model.resolved,
                step: self.outcome.steps,
                fluid: model.fluid.as_ref(),
                disks,
                scene: &self.scene,
                derived: &self.derived,
            };
            let names: Vec<String> = if per_rank {
                let (nx, ny) = model.fluid.size();
                // The pieces are the ranks' slabs of whole columns, as the fluid is cut.
                let slabs =
                    lbm_mpi::Blocks::along(lbm_core::Grid::new_2d(nx, ny)?, 0, self.ranks.count())
                        .context("the fields are cut into one piece of columns per rank")?;
                let starts: Vec<usize> = (0..slabs.ranks()).map(|r| slabs.offset(r)[0]).collect();
                let written = frame.write_piece(&dir, name, &starts, self.ranks.rank())?;
                // Every piece is listed (rank 0 knows their names): a run's files, for copying.
                [written.parallel, written.disks]
                    .into_iter()
                    .chain(written.pieces)
                    .collect()
            } else {
                frame.write_whole(&dir, name)?.into()
            };
            if root {
                for name in names {
                    let path = format!("fields/{name}");
                    if !self.outcome.fields.contains(&path) {
                        self.outcome.fields.push(path);
                    }
                }
            }
        }
        self.write_collections(out)
    }

    /// Writes each model's `.pvd` series in `out/fields` from the frames written so far.
    /// Only frames present in `out` are listed: a run resumed into another folder starts its
    /// series at the checkpoint.
    pub(super) fn write_collections(&self, out: &Path) -> Result<()> {
        if !self.ranks.is_root() {
            return Ok(());
        }
        let kept: Vec<String> = self
            .outcome
            .fields
            .iter()
            .filter(|f| out.join(f).exists())
            .cloned()
            .collect();
        if kept.is_empty() {
            return Ok(());
        }
        output::write_collections(
            &out.join("fields"),
            &self.outcome.models,
            &kept,
            self.derived.dt,
        )
    }
}
