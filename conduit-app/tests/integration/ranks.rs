//! The decomposed validation cases give the one-rank result bit for bit: Taylor-Green (D2Q9 and
//! D3Q19, both streaming schemes, an entropic operator with its statistics), the cavity to its
//! steady state, Couette and the double shear layer, on 2, 3 and 4 ranks run as threads of this
//! process (lbm-mpi's `Threads`; under MPI the same code runs with `mpi::World`, checked by
//! `.ci/run` with `mpirun`).

use conduit_app::dispatch::{LatticeArg, OperatorArg, OperatorSpec, PrecisionArg, StorageArg};
use conduit_app::ranks::Ranks;
use conduit_app::report::Report;
use conduit_app::validate::cavity::{self, Cavity};
use conduit_app::validate::taylor_green::{TaylorGreen, TgRun};
use lbm_core::{Kernel, Streaming};
use lbm_mpi::Threads;

/// `job(ranks)` on `count` ranks, one thread each, results in rank order.
fn on_ranks<R: Send>(count: usize, job: impl Fn(Ranks) -> R + Sync) -> Vec<R> {
    std::thread::scope(|s| {
        let handles: Vec<_> = Threads::world(count)
            .into_iter()
            .map(|t| {
                let job = &job;
                s.spawn(move || job(Ranks::of(t)))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

/// What a Taylor-Green run reports, timing left out, as JSON (NaN and bits kept exact by
/// comparing the values' bit patterns).
fn tg_result(run: &TgRun) -> (usize, u64, u64, u64, String, String) {
    (
        run.n,
        run.steps,
        run.l2_velocity.to_bits(),
        run.decay_rate_ratio.to_bits(),
        format!("{:?}", run.failure),
        format!("{:?}", run.entropic),
    )
}

fn taylor_green(
    lattice: LatticeArg,
    n: usize,
    operator: OperatorArg,
    streaming: Streaming,
    ranks: Ranks,
) -> TgRun {
    taylor_green_at(lattice, n, operator, streaming, 0.8, ranks)
}

fn taylor_green_at(
    lattice: LatticeArg,
    n: usize,
    operator: OperatorArg,
    streaming: Streaming,
    tau: f64,
    ranks: Ranks,
) -> TgRun {
    let job = TaylorGreen {
        n,
        kernel: Kernel::Simd,
        streaming,
        steps: Some(120),
        storage: StorageArg::F64,
        ranks,
    };
    job.run_with(lattice, PrecisionArg::F64, OperatorSpec::new(operator, tau))
        .unwrap()
}

/// A run that leaves the model's range (the vortex at N = 4 starts at Mach 0.55 and barely
/// decays at tau = 0.5001) fails at the same check with the same failing cell on any number of
/// ranks: the slabs agree that one failed, and the whole field names the cell.
#[test]
fn a_failure_on_slabs_is_the_one_rank_failure() {
    let run = |ranks| {
        let tg = taylor_green_at(
            LatticeArg::D2q9,
            4,
            OperatorArg::Bgk,
            Streaming::InPlace,
            0.5001,
            ranks,
        );
        tg_result(&tg)
    };
    let one = run(Ranks::one());
    assert!(
        one.4.contains("local Mach number"),
        "a health failure: {}",
        one.4
    );
    for count in [2, 4] {
        for got in on_ranks(count, run) {
            assert_eq!(got, one, "{count} ranks");
        }
    }
}

#[test]
fn taylor_green_on_slabs_reports_what_one_rank_reports() {
    let cases = [
        (
            LatticeArg::D2q9,
            24,
            OperatorArg::Bgk,
            Streaming::TwoLattice,
        ),
        (LatticeArg::D2q9, 24, OperatorArg::Bgk, Streaming::InPlace),
        (
            LatticeArg::D2q9,
            20,
            OperatorArg::Entropic,
            Streaming::InPlace,
        ),
        (LatticeArg::D3q19, 10, OperatorArg::Trt, Streaming::InPlace),
    ];
    for (lattice, n, operator, streaming) in cases {
        let one = tg_result(&taylor_green(lattice, n, operator, streaming, Ranks::one()));
        assert!(f64::from_bits(one.2).is_finite(), "{one:?}");
        if operator == OperatorArg::Entropic {
            assert!(one.5.contains("solved"), "statistics kept: {}", one.5);
        }
        for count in 2..=4 {
            for run in on_ranks(count, |ranks| {
                tg_result(&taylor_green(lattice, n, operator, streaming, ranks))
            }) {
                assert_eq!(
                    run, one,
                    "{lattice:?} {operator:?} {streaming:?}, {count} ranks"
                );
            }
        }
    }
}

/// A report without what timing and the rank count change.
fn cavity_result(mut report: Report) -> serde_json::Value {
    report.wall_seconds = 0.0;
    report.mlups = 0.0;
    let mut value = serde_json::to_value(&report).unwrap();
    value["details"]
        .as_object_mut()
        .expect("details")
        .remove("ranks");
    value
}

#[test]
fn the_cavity_on_slabs_reaches_the_steady_state_one_rank_reaches() {
    let run = |ranks| {
        let job = Cavity {
            n: 17,
            re: 100.0,
            kernel: Kernel::Simd,
            streaming: Streaming::Auto,
            out: None,
            u_lid: cavity::U_LID,
            steps: None,
            max_steps: None,
            storage: StorageArg::F64,
            ranks,
        };
        let spec = OperatorSpec::new(OperatorArg::Bgk, cavity::tau_for(100.0, 17));
        cavity_result(job.run_with(PrecisionArg::F64, spec).unwrap())
    };
    let one = run(Ranks::one());
    assert_eq!(one["details"]["steady"], true, "{one}");
    for count in [2, 3, 4] {
        for report in on_ranks(count, run) {
            assert_eq!(report, one, "{count} ranks");
        }
    }
}

#[test]
fn reduced_storage_and_too_many_ranks_are_refused_by_name() {
    let errors = on_ranks(2, |ranks| {
        let job = TaylorGreen {
            n: 16,
            kernel: Kernel::Simd,
            streaming: Streaming::Auto,
            steps: Some(10),
            storage: StorageArg::F32,
            ranks,
        };
        let spec = OperatorSpec::new(OperatorArg::Bgk, 0.8);
        job.run_with(LatticeArg::D2q9, PrecisionArg::F64, spec)
            .unwrap_err()
            .to_string()
    });
    for e in errors {
        assert!(
            e.contains("--storage = f32") && e.contains("2 ranks"),
            "{e}"
        );
    }
    let errors = on_ranks(3, |ranks| {
        let job = Cavity {
            n: 2,
            re: 100.0,
            kernel: Kernel::Simd,
            streaming: Streaming::Auto,
            out: None,
            u_lid: cavity::U_LID,
            steps: Some(10),
            max_steps: None,
            storage: StorageArg::F64,
            ranks,
        };
        let spec = OperatorSpec::new(OperatorArg::Bgk, 0.8);
        job.run_with(PrecisionArg::F64, spec)
            .unwrap_err()
            .to_string()
    });
    for e in errors {
        assert!(
            e.contains("ranks = 3 cannot cut the 2 x 2 grid")
                && e.contains("nearest that can: 2 or 4"),
            "{e}"
        );
    }
}

#[test]
fn couette_and_the_shear_layer_on_slabs_report_what_one_rank_reports() {
    use conduit_app::validate::couette::Couette;
    use conduit_app::validate::shear_layer::ShearLayer;
    let couette = |ranks| {
        let job = Couette {
            n: 24,
            kernel: Kernel::Simd,
            streaming: Streaming::InPlace,
            ranks,
        };
        let spec = OperatorSpec::new(OperatorArg::Trt, 0.9);
        cavity_result(job.run_with(PrecisionArg::F64, spec).unwrap())
    };
    // The double shear layer at Re 30000 on 32^2: only the entropic operator holds it.
    let shear = |ranks| {
        let job = ShearLayer {
            n: 32,
            re: 30000.0,
            kappa: 80.0,
            delta: 0.05,
            u0: 0.04,
            periods: 0.5,
            kernel: Kernel::Simd,
            streaming: Streaming::TwoLattice,
            ranks,
        };
        let mut spec = OperatorSpec::new(OperatorArg::Entropic, job.tau());
        spec.threshold = lbm_entropic::DEFAULT_THRESHOLD;
        cavity_result(job.run_with(PrecisionArg::F64, spec).unwrap())
    };
    let one = (couette(Ranks::one()), shear(Ranks::one()));
    assert!(
        one.0["error"]["l2_velocity"].as_f64() < Some(1e-6),
        "{}",
        one.0
    );
    assert!(
        one.1["details"]["entropic"]["solved"].as_u64() > Some(0),
        "{}",
        one.1
    );
    for count in [2, 4] {
        for got in on_ranks(count, |ranks| (couette(ranks.clone()), shear(ranks))) {
            assert_eq!(got, one, "{count} ranks");
        }
    }
}

/// A short conduit of the default scene's physics whose disks straddle the cuts between 2 and
/// 3 ranks (columns 500, 334 and 667 of 1,000), one of them released a cell above the bed so
/// that it lands (a particle-wall contact) within the run; both force models.
fn straddling_scene() -> conduit_app::scene::Scene {
    let mut text = conduit_app::scene::DEFAULT_SCENE.to_string();
    let first_disk = text.find("[[particles.disk]]").unwrap();
    let validity = text.find("[validity]").unwrap();
    text.replace_range(
        first_disk..validity,
        "[[particles.disk]]\nx = 0.5\ny = 0.0046\nradius = 0.0035\n\n\
         [[particles.disk]]\nx = 0.3338\ny = 0.030\nradius = 0.0045\n\n\
         [[particles.disk]]\nx = 0.6668\ny = 0.020\nradius = 0.0030\n\n",
    );
    let text = text
        .replace("duration = 0.6 ", "duration = 0.075 ")
        .replace("release_time = 0.05 ", "release_time = 0.02 ")
        .replace("field_interval = 0.2 ", "field_interval = 0.025 ");
    conduit_app::scene::Scene::from_toml(&text).unwrap()
}

/// What a conduit run computed, bit for bit: the outcome less its timing and identity, and the
/// velocity and density of every cell of every model at the end.
fn conduit_result(run: &mut conduit_app::run::Run) -> (String, Vec<u64>) {
    let o = run.outcome();
    let outcome = format!(
        "{} {:?} {:?} {:?} {} {:?} {:?} {:?}",
        o.steps, o.samples, o.collisions, o.validity, o.impulses, o.entropic, o.failure, o.models
    );
    (outcome, run.fluid_bits())
}

/// The default scene's physics on 2 and 3 ranks gives the one-rank run bit for bit
/// (trajectories, forces, contacts, validity figures, the final fields), with disks lying
/// across the cuts and one landing on the bed.
#[test]
fn the_conduit_on_ranks_is_the_one_rank_conduit() {
    use conduit_app::run::Run;
    let run_on = |ranks: Ranks| {
        let mut run = Run::on(straddling_scene(), ranks).unwrap();
        run.advance_monitored(run.derived().steps).unwrap();
        conduit_result(&mut run)
    };
    let one = run_on(Ranks::one());
    assert!(
        one.0.contains("particle-wall"),
        "a disk lands within the run: {}",
        &one.0[..200.min(one.0.len())]
    );
    for count in [2, 3] {
        for (rank, result) in on_ranks(count, run_on).into_iter().enumerate() {
            assert!(
                result.0 == one.0,
                "{count} ranks, rank {rank}: outcome differs"
            );
            assert!(
                result.1 == one.1,
                "{count} ranks, rank {rank}: fields differ"
            );
        }
    }
    // In-place streaming (one buffer, its layout alternating between steps) on the slabs too.
    let in_place = on_ranks(2, |ranks| {
        let mut scene = straddling_scene();
        scene.lattice.streaming = conduit_app::dispatch::StreamingArg::InPlace;
        let mut run = Run::on(scene, ranks).unwrap();
        run.advance_monitored(run.derived().steps).unwrap();
        conduit_result(&mut run)
    });
    for (rank, result) in in_place.into_iter().enumerate() {
        assert!(result == one, "in place on 2 ranks, rank {rank}: differs");
    }
}

/// A checkpoint written on 2 ranks resumes on 1, 3 and 4 to the run that never stopped, bit for
/// bit (every output file of the resumed runs compared with the uninterrupted run's).
#[test]
fn a_checkpoint_of_two_ranks_resumes_on_one_three_and_four() {
    use conduit_app::run::{Options, Run, checkpoint};
    let tmp = std::env::temp_dir().join(format!("conduit-ranks-ckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let options = |out: std::path::PathBuf, every: Option<u64>| Options {
        out: Some(out),
        checkpoint_every: every,
        progress_bar: false,
        progress: false,
        keep_checkpoints: 0,
        handle_signals: false,
    };
    let whole = tmp.join("whole");
    let two = tmp.join("two");
    for dir in [&whole, &two] {
        std::fs::create_dir_all(dir).unwrap();
    }
    let mut reference = Run::new(straddling_scene()).unwrap();
    let steps = reference.derived().steps;
    reference.run_to_end(&options(whole.clone(), None)).unwrap();
    let expected = conduit_result(&mut reference);
    // Two ranks write checkpoints (rank 0 does) half way and run on.
    let halfway = steps / 2;
    on_ranks(2, |ranks| {
        let mut run = Run::on(straddling_scene(), ranks).unwrap();
        run.run_to_end(&options(two.clone(), Some(halfway)))
            .unwrap();
        conduit_result(&mut run)
    })
    .into_iter()
    .for_each(|r| assert!(r == expected, "2 ranks differ from 1"));
    let file = two.join(checkpoint::file_name(halfway));
    assert!(file.exists(), "{}", file.display());
    for count in [1, 3, 4] {
        let out = tmp.join(format!("resumed-{count}"));
        std::fs::create_dir_all(&out).unwrap();
        let results = on_ranks(count, |ranks| {
            let mut run = checkpoint::read_on(&file, ranks).unwrap();
            assert_eq!(run.outcome().steps, halfway);
            run.run_to_end(&options(out.clone(), None)).unwrap();
            conduit_result(&mut run)
        });
        for (rank, r) in results.into_iter().enumerate() {
            assert!(
                r.0 == expected.0,
                "resumed on {count} ranks, rank {rank}: outcome differs"
            );
            assert!(
                r.1 == expected.1,
                "resumed on {count} ranks, rank {rank}: fields differ"
            );
        }
        // The trajectories and contacts written by the resumed run's rank 0 are the whole run's.
        for name in ["trajectories.csv", "collisions.csv"] {
            let (a, b) = (
                std::fs::read_to_string(whole.join(name)).unwrap(),
                std::fs::read_to_string(out.join(name)).unwrap(),
            );
            assert!(a == b, "{name} resumed on {count} ranks differs");
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// The pieces a parallel image (`.pvti`) names: each one's extent and file.
fn pvti_pieces(text: &str) -> Vec<([usize; 6], String)> {
    text.split("<Piece Extent=\"")
        .skip(1)
        .map(|rest| {
            let (extent, rest) = rest.split_once('"').unwrap();
            let source = rest.split("Source=\"").nth(1).unwrap();
            let extent: Vec<usize> = extent.split(' ').map(|v| v.parse().unwrap()).collect();
            (
                extent.try_into().unwrap(),
                source.split('"').next().unwrap().into(),
            )
        })
        .collect()
}

/// With `run.field_files = "per-rank"` each of 1, 2 and 3 ranks writes its piece of every
/// frame and rank 0 a `.pvti` naming them; the pieces, assembled as VTK's parallel reader
/// does (each piece at its extent), hold the whole frame's values bit for bit, cover it, and
/// share one column with the next; the disks, the CSVs and the series (`.pvti` for `.vti`) are
/// the whole run's.
#[test]
fn per_rank_pieces_assemble_to_the_whole_frames() {
    use conduit_app::run::{Options, Run};
    use conduit_app::scene::FieldFiles;
    use conduit_app::vtk::read_image;
    let tmp = std::env::temp_dir().join(format!("conduit-ranks-pieces-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let scene = |files: FieldFiles| {
        let mut scene = straddling_scene();
        scene.run.duration = 0.025;
        scene.run.field_interval = 0.0125;
        scene.run.field_files = files;
        scene
    };
    let options = |out: &std::path::Path| Options {
        out: Some(out.to_path_buf()),
        checkpoint_every: None,
        progress_bar: false,
        progress: false,
        keep_checkpoints: 0,
        handle_signals: false,
    };
    let whole = tmp.join("whole");
    std::fs::create_dir_all(&whole).unwrap();
    Run::new(scene(FieldFiles::Whole))
        .unwrap()
        .run_to_end(&options(&whole))
        .unwrap();
    let frames: Vec<String> = std::fs::read_dir(whole.join("fields"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".vti"))
        .collect();
    // Two models, three frames each (steps 0, 120, 240).
    assert_eq!(frames.len(), 6, "{frames:?}");
    for count in [1, 2, 3] {
        let out = tmp.join(format!("pieces-{count}"));
        std::fs::create_dir_all(&out).unwrap();
        on_ranks(count, |ranks| {
            Run::on(scene(FieldFiles::PerRank), ranks)
                .unwrap()
                .run_to_end(&options(&out))
                .unwrap();
        });
        for frame in &frames {
            let reference = read_image(&whole.join("fields").join(frame)).unwrap();
            let [_, nx1, _, ny1, ..] = reference.extent;
            let (nx, ny) = (nx1 + 1, ny1 + 1);
            let pvti = out.join("fields").join(frame.replace(".vti", ".pvti"));
            let pieces = pvti_pieces(&std::fs::read_to_string(&pvti).unwrap());
            assert_eq!(pieces.len(), count, "{count} ranks, {frame}: pieces");
            let mut covered = vec![false; nx * ny];
            for (k, (extent, source)) in pieces.iter().enumerate() {
                let piece = read_image(&out.join("fields").join(source)).unwrap();
                assert_eq!(&piece.extent, extent, "{source}: its extent is the .pvti's");
                if k + 1 < count {
                    assert_eq!(extent[1], pieces[k + 1].0[0], "{source} shares a column");
                }
                let width = extent[1] + 1 - extent[0];
                assert_eq!(piece.arrays.len(), reference.arrays.len(), "{source}");
                for ((info, bytes), (whole_info, whole_bytes)) in
                    piece.arrays.iter().zip(&reference.arrays)
                {
                    assert_eq!(info, whole_info, "{source}");
                    let size = bytes.len() / (width * ny);
                    for y in 0..ny {
                        for x in extent[0]..=extent[1] {
                            let at = (y * width + x - extent[0]) * size;
                            let whole_at = (y * nx + x) * size;
                            assert!(
                                bytes[at..at + size] == whole_bytes[whole_at..whole_at + size],
                                "{count} ranks, {source}, {}: point ({x}, {y}) differs",
                                info.name
                            );
                            covered[y * nx + x] = true;
                        }
                    }
                }
            }
            assert!(
                covered.iter().all(|&c| c),
                "{count} ranks, {frame}: covered"
            );
        }
        for name in ["trajectories.csv", "collisions.csv", "forces.csv"] {
            let a = std::fs::read(whole.join(name)).unwrap();
            assert!(
                a == std::fs::read(out.join(name)).unwrap(),
                "{count} ranks: {name}"
            );
        }
        for entry in std::fs::read_dir(whole.join("fields")).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            let read = |dir: &std::path::Path| std::fs::read(dir.join("fields").join(&name));
            if name.ends_with(".vtp") {
                assert!(
                    read(&whole).unwrap() == read(&out).unwrap(),
                    "{count} ranks: {name}"
                );
            } else if name.ends_with(".pvd") {
                let series = String::from_utf8(read(&out).unwrap()).unwrap();
                let expected = String::from_utf8(read(&whole).unwrap()).unwrap();
                assert_eq!(
                    series.replace(".pvti", ".vti"),
                    expected,
                    "{count} ranks: {name}"
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// Every rank learns the first failing rank's message (in rank order), or that none failed.
#[test]
fn every_rank_learns_the_first_failing_rank_and_its_message() {
    let got = on_ranks(3, |ranks| {
        let rank = ranks.rank();
        let none = ranks.first_message(None);
        let mine = (rank > 0).then(|| format!("rank {rank}'s disk is full"));
        (none, ranks.first_message(mine))
    });
    for (none, first) in got {
        assert_eq!(none, None);
        assert_eq!(first, Some((1, "rank 1's disk is full".to_string())));
    }
    assert_eq!(
        Ranks::one().first_message(Some("x".into())),
        Some((0, "x".into()))
    );
}

/// A rank that cannot write its piece of a frame (a folder stands where its file goes) stops
/// every rank at that step, each with that rank's reason, and rank 0 keeps what was computed:
/// the trajectories up to that step.
#[test]
fn a_piece_that_cannot_be_written_stops_every_rank_with_its_reason() {
    use conduit_app::run::{Options, Run};
    use conduit_app::scene::FieldFiles;
    let out =
        std::env::temp_dir().join(format!("conduit-ranks-piece-fault-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut scene = straddling_scene();
    scene.run.duration = 0.025;
    scene.run.field_interval = 0.0125;
    scene.run.field_files = FieldFiles::PerRank;
    let derived = Run::new(scene.clone()).unwrap().derived().clone();
    // The second frame; the last trajectory sample at or before it.
    let frame = derived.field_every;
    let last_sample = frame / derived.trajectory_every * derived.trajectory_every;
    assert!(frame > 0 && frame < derived.steps && last_sample > 0);
    // Rank 1's piece of the resolved model's second frame cannot be written.
    let piece = format!("resolved_{frame:08}_p1.vti");
    std::fs::create_dir_all(out.join("fields").join(&piece)).unwrap();
    let results = on_ranks(2, |ranks| {
        let mut run = Run::on(scene.clone(), ranks).unwrap();
        let options = Options {
            out: Some(out.clone()),
            checkpoint_every: None,
            progress_bar: false,
            progress: false,
            keep_checkpoints: 0,
            handle_signals: false,
        };
        let stopped = run.run_to_end(&options).map_err(|e| format!("{e:#}"));
        (stopped, run.outcome().steps)
    });
    for (rank, (stopped, steps)) in results.into_iter().enumerate() {
        let message = stopped.expect_err("the run stops");
        assert_eq!(steps, frame, "rank {rank} stops at the frame's step");
        // Rank 1 has its own error; the others name rank 1 before its message.
        assert!(
            message.contains(&format!("stopped at step {frame}"))
                && (rank == 1 || message.contains("rank 1: "))
                && message.contains(&piece),
            "rank {rank}: {message}"
        );
    }
    let trajectories = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let written = trajectories
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2)?.parse::<u64>().ok())
        .max();
    assert_eq!(
        written,
        Some(last_sample),
        "the samples up to the stop are kept"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// On several ranks Grad's surface rule (it reads two nodes from the surface, past a slab's
/// one-cell halo) is refused, naming the key and what to use instead.
#[test]
fn grad_surface_on_ranks_is_refused_by_name() {
    use conduit_app::run::Run;
    let refusals = on_ranks(2, |ranks| {
        let mut scene = straddling_scene();
        scene.particles.surface = conduit_app::scene::SceneSurface::Grad;
        Run::on(scene, ranks).err().map(|e| format!("{e:#}"))
    });
    for refusal in refusals {
        let refusal = refusal.expect("Grad's rule on 2 ranks is refused");
        assert!(
            refusal.contains("particles.surface") && refusal.contains("interpolated"),
            "{refusal}"
        );
    }
}

/// A scene without disks (the bare channel, model "fluid") on 2 ranks is the one-rank run.
#[test]
fn the_bare_channel_on_ranks_is_the_one_rank_channel() {
    use conduit_app::run::Run;
    let run_on = |ranks: Ranks| {
        let mut scene = straddling_scene();
        scene.particles.disk.clear();
        scene.run.duration = 0.01;
        scene.particles.release_time = 0.0;
        let mut run = Run::on(scene, ranks).unwrap();
        run.advance_monitored(run.derived().steps).unwrap();
        conduit_result(&mut run)
    };
    let one = run_on(Ranks::one());
    assert!(one.0.contains("\"fluid\""), "{}", one.0);
    for (rank, result) in on_ranks(2, run_on).into_iter().enumerate() {
        assert!(result == one, "rank {rank} differs");
    }
}

/// Issue 45: a refusal that only a rank other than 0 meets before the first step (its own scene
/// file missing or out of range, its own checkpoint unreadable) stops every rank with an error,
/// each naming that rank and its reason, so that rank 0 prints it (`conduit` exits 2 on every
/// rank; the others stay silent about an agreed refusal).
#[test]
fn a_refusal_only_a_non_root_rank_meets_stops_every_rank_with_its_reason() {
    use conduit_app::ranks::is_agreed;
    use conduit_app::run::command::{ResumeArgs, RunArgs, RunOptions, resume_on, run_on};
    let tmp = std::env::temp_dir().join(format!("conduit-ranks-refusal-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let good = tmp.join("good.toml");
    std::fs::write(&good, "[run]\nduration = 0.06\n").unwrap();
    let bad_value = tmp.join("bad.toml");
    std::fs::write(
        &bad_value,
        "[run]\nduration = 0.01\n[fluid]\nviscosity = nan\n",
    )
    .unwrap();
    let not_a_checkpoint = tmp.join("broken.ckpt");
    std::fs::write(&not_a_checkpoint, "not a checkpoint\n").unwrap();
    let options = RunOptions {
        checkpoint_every: None,
        quiet: true,
        overwrite: false,
        keep_checkpoints: 0,
        allow_long: false,
    };
    let run_args = |scene: std::path::PathBuf| RunArgs {
        scene: Some(scene),
        out: None,
        dry_run: true,
        run: options.clone(),
    };
    // (what rank 1 alone is given, what its reason says)
    let cases = [
        (tmp.join("missing.toml"), "cannot read the scene file"),
        (bad_value.clone(), "fluid.viscosity"),
    ];
    for (rank_one_scene, reason) in &cases {
        let results = on_ranks(3, |ranks| {
            let scene = if ranks.rank() == 1 {
                rank_one_scene.clone()
            } else {
                good.clone()
            };
            run_on(&run_args(scene), false, ranks)
                .map(|_| ())
                .map_err(|e| (format!("{e:#}"), is_agreed(&e)))
        });
        for (rank, result) in results.into_iter().enumerate() {
            let (message, agreed) = result.expect_err("every rank refuses");
            assert!(
                message.contains("rank 1: ") && message.contains(reason) && agreed,
                "rank {rank}: {message}"
            );
        }
    }
    // All ranks given the good scene run their dry run.
    for result in on_ranks(2, |ranks| {
        run_on(&run_args(good.clone()), false, ranks).map(|_| ())
    }) {
        result.unwrap();
    }
    // A checkpoint only rank 2 cannot read.
    let missing_checkpoint = tmp.join("missing.ckpt");
    let results = on_ranks(3, |ranks| {
        let checkpoint = match ranks.rank() {
            2 => not_a_checkpoint.clone(),
            _ => missing_checkpoint.clone(),
        };
        let args = ResumeArgs {
            checkpoint,
            out: Some(tmp.clone()),
            run: options.clone(),
        };
        resume_on(&args, false, ranks)
            .map(|_| ())
            .map_err(|e| format!("{e:#}"))
    });
    for (rank, result) in results.into_iter().enumerate() {
        // The first failing rank in rank order is reported: rank 0 here.
        let message = result.expect_err("every rank refuses");
        assert!(
            message.contains("cannot open the checkpoint") && !message.contains("rank 2"),
            "rank {rank}: {message}"
        );
    }
    // Ranks 0 and 1 read a valid checkpoint of the good scene; rank 2 is given a broken file.
    let valid = tmp.join("valid.ckpt");
    let scene = conduit_app::scene::Scene::from_file(&good).unwrap();
    conduit_app::run::checkpoint::write(&conduit_app::run::Run::new(scene).unwrap(), &valid)
        .unwrap();
    let results = on_ranks(3, |ranks| {
        let checkpoint = if ranks.rank() == 2 {
            not_a_checkpoint.clone()
        } else {
            valid.clone()
        };
        let args = ResumeArgs {
            checkpoint,
            out: Some(tmp.join("resumed")),
            run: options.clone(),
        };
        resume_on(&args, false, ranks)
            .map(|_| ())
            .map_err(|e| (format!("{e:#}"), is_agreed(&e)))
    });
    for (rank, result) in results.into_iter().enumerate() {
        let (message, agreed) = result.expect_err("every rank refuses");
        assert!(
            message.contains("rank 2: ")
                && message.contains("is not a conduit checkpoint")
                && agreed,
            "rank {rank}: {message}"
        );
    }
    assert!(
        !tmp.join("resumed").exists(),
        "nothing is written when a rank refuses"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
