//! `clothc-farm`: a pipeline as Slurm jobs — `clothc farm PIPELINE --slurm --pieces N`.
//!
//! A farmed render is three kinds of job, submitted with the ordinary `sbatch`:
//! 1. **prepare**: `clothc run PIPELINE --cache DIR --prepare` compiles and precomputes what
//!    the scene needs into the stage cache, which must live on storage every node sees;
//! 2. **pieces**: a job array (`sbatch --array=0-(N-1)`, `afterok` on the prepare job); task
//!    `K` runs `clothc run PIPELINE --cache DIR --piece K/N`, a share of every pixel's
//!    samples, written atomically to `OUTPUT/pieces/piece-K-of-N.exr`;
//! 3. **merge**: `clothc run PIPELINE --cache DIR --merge-pieces N` (`afterok` on the array)
//!    adds the pieces into the image — byte-identical to `clothc run`'s — and writes the
//!    report and the timings.
//!
//! The scripts and the job ids go to `OUTPUT/farm/` (`prepare.sh`, `piece.sh`, `merge.sh`,
//! `farm.ron`, `logs/`). [`status`] asks Slurm (`scontrol`) and the piece files where each
//! job stands; [`resume`] resubmits only the pieces whose file is missing or invalid and
//! whose job is no longer queued or running, and a merge after them. A failing piece stops
//! the merge (Slurm cancels a job whose `afterok` cannot be met), and `status` says which
//! piece failed and the last line of its log. The format of `farm.ron`:
//!
//! ```text
//! (format: 1, pipeline: "/w/pipelines/lamp.ron", cwd: "/w", exe: "/w/target/release/clothc",
//!  cache: "/shared/cache", pieces: 4, spp: 128, extra: [], partition: None, cpus_per_task: 1,
//!  prepare: 101, rounds: [(array: 102, indices: [0, 1, 2, 3], merge: 103)])
//! ```

pub mod script;
pub mod slurm;

use clothc_pipeline::pieces::{check_count, piece_path, piece_range, plan};
use clothc_pipeline::quality::Quality;
use clothc_pipeline::RunOptions;
use clothc_render::piece::Piece;
use script::ScriptContext;
use serde::{Deserialize, Serialize};
use slurm::JobInfo;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The `farm.ron` format's version.
pub const STATE_FORMAT: u32 = 1;

/// What `clothc farm PIPELINE --slurm` was asked.
#[derive(Clone, Debug)]
pub struct FarmOptions {
    pub pipeline: PathBuf,
    pub pieces: u32,
    pub partition: Option<String>,
    /// The shared stage cache (default: the pipeline's `cache`).
    pub cache: Option<PathBuf>,
    pub cpus_per_task: u32,
    pub spp: Option<u32>,
    pub quality: Option<Quality>,
    /// Print the scripts and the commands, submit nothing.
    pub dry_run: bool,
    /// The clothc executable the jobs run.
    pub exe: PathBuf,
}

/// One submission of pieces and the merge after them (the first, then one per resume).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Round {
    pub array: u64,
    pub indices: Vec<u32>,
    pub merge: u64,
}

/// `OUTPUT/farm/farm.ron`: what was submitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FarmState {
    pub format: u32,
    pub pipeline: PathBuf,
    pub cwd: PathBuf,
    pub exe: PathBuf,
    pub cache: PathBuf,
    pub pieces: u32,
    pub spp: u32,
    pub extra: Vec<String>,
    pub partition: Option<String>,
    pub cpus_per_task: u32,
    pub prepare: u64,
    pub rounds: Vec<Round>,
}

fn absolute(p: &Path) -> Result<PathBuf, String> {
    if p.is_absolute() {
        Ok(p.to_path_buf())
    } else {
        Ok(std::env::current_dir()
            .map_err(|e| format!("cannot read the current directory: {e}"))?
            .join(p))
    }
}

/// Paths that are plainly local to one machine (other nodes never see them).
pub fn plainly_local(p: &Path) -> bool {
    ["/tmp", "/var/tmp", "/dev/shm", "/run"]
        .iter()
        .any(|l| p.starts_with(l))
}

fn farm_dir(output: &Path) -> PathBuf {
    output.join("farm")
}

fn extra_args(spp: Option<u32>, quality: Option<Quality>) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(n) = spp {
        v.extend(["--spp".to_string(), n.to_string()]);
    }
    if let Some(q) = quality {
        v.extend(["--quality".to_string(), q.name().to_string()]);
    }
    v
}

fn context<'a>(s: &'a FarmState, fd: &'a Path, name: &'a str) -> ScriptContext<'a> {
    ScriptContext {
        exe: &s.exe,
        pipeline: &s.pipeline,
        cache: &s.cache,
        cwd: &s.cwd,
        farm_dir: fd,
        name,
        pieces: s.pieces,
        partition: s.partition.as_deref(),
        cpus_per_task: s.cpus_per_task,
        extra: &s.extra,
    }
}

/// What a submission (or a dry run) did, to print.
#[derive(Clone, Debug)]
pub struct Submitted {
    pub text: String,
    pub warnings: Vec<String>,
    pub state: Option<FarmState>,
}

/// Submits a pipeline as prepare, piece-array and merge jobs (or, dry, prints them).
pub fn submit(o: &FarmOptions) -> Result<Submitted, String> {
    if o.pieces == 0 {
        return Err("--pieces 0: a render needs at least 1 piece".into());
    }
    if o.cpus_per_task == 0 {
        return Err("--cpus-per-task 0: a job needs at least 1 CPU".into());
    }
    let pipeline = absolute(&o.pipeline)?;
    let ropts = RunOptions {
        spp: o.spp,
        quality: o.quality,
        cache: o.cache.clone(),
        ..Default::default()
    };
    let p = plan(&pipeline, &ropts).map_err(|e| e.to_string())?;
    check_count(o.pieces, p.spp).map_err(|e| format!("--pieces {}: {e}", o.pieces))?;
    let cache = absolute(&p.cache)?;
    let output = absolute(&p.output)?;
    let mut warnings = Vec::new();
    if plainly_local(&cache) {
        warnings.push(format!(
            "the cache {} looks local to this machine: every node must see the cache (and the output {}); give --cache on shared storage unless the cluster is this one machine",
            cache.display(),
            output.display()
        ));
    }
    let state = FarmState {
        format: STATE_FORMAT,
        pipeline: pipeline.clone(),
        cwd: std::env::current_dir()
            .map_err(|e| format!("cannot read the current directory: {e}"))?,
        exe: absolute(&o.exe)?,
        cache,
        pieces: o.pieces,
        spp: p.spp,
        extra: extra_args(o.spp, o.quality),
        partition: o.partition.clone(),
        cpus_per_task: o.cpus_per_task,
        prepare: 0,
        rounds: Vec::new(),
    };
    let fd = farm_dir(&output);
    let c = context(&state, &fd, &p.name);
    let scripts = [
        ("prepare.sh", script::prepare(&c)),
        ("piece.sh", script::piece(&c)),
        ("merge.sh", script::merge(&c)),
    ];
    let last = o.pieces - 1;
    if o.dry_run {
        let mut t = String::new();
        for (name, text) in &scripts {
            let _ = writeln!(t, "# ---- {} ----\n{text}", fd.join(name).display());
        }
        let _ = writeln!(
            t,
            "# ---- the submission ----\nP=$(sbatch --parsable {0}/prepare.sh)\nA=$(sbatch --parsable --dependency=afterok:$P --array=0-{last} {0}/piece.sh)\nsbatch --parsable --dependency=afterok:$A {0}/merge.sh",
            fd.display()
        );
        return Ok(Submitted {
            text: t,
            warnings,
            state: None,
        });
    }
    if let Ok(old) = read_state(&fd) {
        let busy = in_flight_jobs(&old)?;
        if !busy.is_empty() {
            return Err(format!(
                "a farm of this pipeline is still queued or running (jobs {}): see `clothc farm status {}`, or `scancel` them first",
                busy.join(", "),
                o.pipeline.display()
            ));
        }
    }
    std::fs::create_dir_all(fd.join("logs"))
        .map_err(|e| format!("cannot create {}: {e}", fd.join("logs").display()))?;
    for (name, text) in &scripts {
        write_file(&fd.join(name), text)?;
    }
    let mut state = state;
    state.prepare = slurm::sbatch(&fd.join("prepare.sh"), &[], None)?;
    let array = slurm::sbatch(
        &fd.join("piece.sh"),
        &[state.prepare.to_string()],
        Some(&format!("0-{last}")),
    )?;
    let merge = slurm::sbatch(&fd.join("merge.sh"), &[array.to_string()], None)?;
    state.rounds.push(Round {
        array,
        indices: (0..o.pieces).collect(),
        merge,
    });
    save_state(&fd, &state)?;
    let text = format!(
        "submitted {} ({} pieces of {} spp): prepare job {}, piece array {array} (0-{last}), merge job {merge}\nscripts and logs in {}; follow it with `clothc farm status {}`",
        p.name,
        o.pieces,
        p.spp,
        state.prepare,
        fd.display(),
        o.pipeline.display()
    );
    Ok(Submitted {
        text,
        warnings,
        state: Some(state),
    })
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    clothc_render::film::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}

fn save_state(fd: &Path, s: &FarmState) -> Result<(), String> {
    let text = ron::ser::to_string_pretty(s, ron::ser::PrettyConfig::default())
        .map_err(|e| e.to_string())?;
    write_file(&fd.join("farm.ron"), &(text + "\n"))
}

fn read_state(fd: &Path) -> Result<FarmState, String> {
    let path = fd.join("farm.ron");
    let text = clothc_bundle_text(&path)?;
    let s: FarmState = ron::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if s.format != STATE_FORMAT {
        return Err(format!(
            "{}: farm format {} (this clothc reads {STATE_FORMAT})",
            path.display(),
            s.format
        ));
    }
    Ok(s)
}

fn clothc_bundle_text(path: &Path) -> Result<String, String> {
    clothc_pipeline::run::read_text(path, "a farm state file").map_err(|e| {
        if !path.exists() {
            format!(
                "{} does not exist: this pipeline was not farmed from here (`clothc farm PIPELINE --slurm` submits it)",
                path.display()
            )
        } else {
            format!("{}: {e}", path.display())
        }
    })
}

/// Job ids of the farm that Slurm still has queued or running.
fn in_flight_jobs(s: &FarmState) -> Result<Vec<String>, String> {
    let mut ids = vec![s.prepare];
    for r in &s.rounds {
        ids.push(r.array);
        ids.push(r.merge);
    }
    let mut busy = Vec::new();
    for id in ids {
        if slurm::show_job(id)?.iter().any(JobInfo::in_flight) {
            busy.push(id.to_string());
        }
    }
    Ok(busy)
}

/// Where one piece stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PieceState {
    /// Its file is there and valid (for every model).
    Done,
    Pending(String),
    Running,
    /// Its job ended without a valid piece: the state, exit code and the log's last line.
    Failed {
        state: String,
        exit: String,
        why: String,
    },
    /// Neither a file nor a job Slurm knows.
    Missing,
}

/// Where a farmed render stands.
#[derive(Clone, Debug)]
pub struct Status {
    pub state: FarmState,
    pub farm_dir: PathBuf,
    pub image: PathBuf,
    pub prepare: Option<JobInfo>,
    /// Per piece: its state and the job (`ARRAY_K`) that last ran it.
    pub pieces: Vec<(PieceState, String)>,
    pub merge: Option<JobInfo>,
    pub merge_id: u64,
}

fn log_tail(path: &Path) -> String {
    use std::io::{Read, Seek, SeekFrom};
    let Ok(mut f) = std::fs::File::open(path) else {
        return String::new();
    };
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let _ = f.seek(SeekFrom::Start(len.saturating_sub(4096)));
    let mut buf = Vec::new();
    let _ = f.take(4096).read_to_end(&mut buf);
    String::from_utf8_lossy(&buf)
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .trim()
        .to_string()
}

/// Asks Slurm and the piece files where the farm of `pipeline` stands.
pub fn status(pipeline: &Path) -> Result<Status, String> {
    let p = plan(pipeline, &RunOptions::default()).map_err(|e| e.to_string())?;
    let fd = farm_dir(&absolute(&p.output)?);
    let state = read_state(&fd)?;
    let model_dirs: Vec<PathBuf> = p
        .model_dirs
        .iter()
        .map(|d| absolute(d))
        .collect::<Result<_, _>>()?;
    let prepare = slurm::show_job(state.prepare)?.into_iter().next();
    let mut arrays = std::collections::HashMap::new();
    for r in &state.rounds {
        arrays.insert(r.array, slurm::show_job(r.array)?);
    }
    let mut pieces = Vec::new();
    for k in 0..state.pieces {
        let range = piece_range(k, state.pieces, state.spp);
        let valid = model_dirs.iter().all(|d| {
            Piece::read(&piece_path(d, k, state.pieces)).is_ok_and(|p| p.header.samples == range)
        });
        let round = state.rounds.iter().rev().find(|r| r.indices.contains(&k));
        let job = round.map_or(String::new(), |r| format!("{}_{k}", r.array));
        let info = round.and_then(|r| slurm::task_info(&arrays[&r.array], k));
        let st = if valid {
            PieceState::Done
        } else {
            match info {
                Some(i) if i.state == "PENDING" => PieceState::Pending(i.reason.clone()),
                Some(i) if i.in_flight() => PieceState::Running,
                Some(i) => {
                    let log = fd
                        .join("logs")
                        .join(format!("piece-{k}-{}.log", round.map_or(0, |r| r.array)));
                    let mut why = log_tail(&log);
                    if why.is_empty() {
                        why = if i.state == "CANCELLED" {
                            "cancelled before it wrote its piece".into()
                        } else {
                            format!("no log at {}", log.display())
                        };
                    } else if i.completed() {
                        why = format!(
                            "the job completed but its piece is missing or invalid ({why})"
                        );
                    }
                    PieceState::Failed {
                        state: i.state.clone(),
                        exit: i.exit.clone(),
                        why,
                    }
                }
                None => PieceState::Missing,
            }
        };
        pieces.push((st, job));
    }
    let merge_id = state.rounds.last().map_or(0, |r| r.merge);
    let merge = slurm::show_job(merge_id)?.into_iter().next();
    Ok(Status {
        image: model_dirs
            .first()
            .cloned()
            .unwrap_or_default()
            .join("image.exr"),
        state,
        farm_dir: fd,
        prepare,
        pieces,
        merge,
        merge_id,
    })
}

impl Status {
    /// Every piece is done and the merge completed.
    pub fn complete(&self) -> bool {
        self.pieces.iter().all(|(s, _)| *s == PieceState::Done)
            && self.merge.as_ref().is_some_and(JobInfo::completed)
            && self.image.is_file()
    }

    /// The status as a table for people.
    pub fn render(&self) -> String {
        let s = &self.state;
        let job = |i: &Option<JobInfo>| {
            i.as_ref().map_or("unknown to Slurm now".to_string(), |i| {
                if i.reason.is_empty() || i.reason == "None" {
                    i.state.to_lowercase()
                } else {
                    format!("{} ({})", i.state.to_lowercase(), i.reason)
                }
            })
        };
        let mut t = format!(
            "farm of {}: {} pieces of {} spp, cache {}\n",
            s.pipeline.display(),
            s.pieces,
            s.spp,
            s.cache.display()
        );
        let _ = writeln!(t, "  prepare  job {:<10} {}", s.prepare, job(&self.prepare));
        for (k, (st, id)) in self.pieces.iter().enumerate() {
            let what = match st {
                PieceState::Done => "done".to_string(),
                PieceState::Pending(r) => format!("pending ({r})"),
                PieceState::Running => "running".to_string(),
                PieceState::Failed { state, exit, why } => {
                    format!("failed: {} (exit {exit}): {why}", state.to_lowercase())
                }
                PieceState::Missing => "missing: no piece file, and Slurm has no record of its job (cancelled before it started, or purged)".to_string(),
            };
            let _ = writeln!(t, "  piece {k:<2} job {id:<10} {what}");
        }
        let merge = match &self.merge {
            Some(i) if i.reason == "DependencyNeverSatisfied" => format!(
                "{}: it did not run, because a piece it waits for failed; `clothc farm resume` resubmits the failed pieces and a merge",
                i.state.to_lowercase()
            ),
            Some(i) if !i.completed() && !i.in_flight() => format!(
                "{} (exit {}): {}",
                i.state.to_lowercase(),
                i.exit,
                log_tail(&self.farm_dir.join("logs").join(format!("merge-{}.log", self.merge_id)))
            ),
            other => job(other),
        };
        let _ = writeln!(t, "  merge    job {:<10} {merge}", self.merge_id);
        let _ = writeln!(
            t,
            "  image    {}",
            if self.complete() {
                format!("done: {}", self.image.display())
            } else {
                "not yet".to_string()
            }
        );
        t
    }
}

/// Resubmits the pieces whose file is missing or invalid and whose job is no longer queued or
/// running, and a merge after them (cancelling a merge still waiting); dry, says what it
/// would submit.
pub fn resume(pipeline: &Path, dry_run: bool) -> Result<String, String> {
    let st = status(pipeline)?;
    if st.complete() {
        return Ok(format!(
            "nothing to resume: the image is complete ({})",
            st.image.display()
        ));
    }
    let mut state = st.state.clone();
    let to_run: Vec<u32> = st
        .pieces
        .iter()
        .enumerate()
        .filter(|(_, (s, _))| matches!(s, PieceState::Failed { .. } | PieceState::Missing))
        .map(|(k, _)| k as u32)
        .collect();
    let waiting: Vec<String> = st
        .pieces
        .iter()
        .filter(|(s, _)| matches!(s, PieceState::Pending(_) | PieceState::Running))
        .map(|(_, id)| id.clone())
        .collect();
    let prepare_ok = st
        .prepare
        .as_ref()
        .is_some_and(|i| i.completed() || i.in_flight());
    let merge_waiting = st.merge.as_ref().is_some_and(JobInfo::in_flight);
    let mut t = String::new();
    if dry_run {
        let _ = writeln!(
            t,
            "would resubmit: {}pieces [{}] (waiting on {}), and a new merge{}",
            if prepare_ok { "" } else { "the prepare job, " },
            slurm::array_spec(&to_run),
            if waiting.is_empty() {
                "none".to_string()
            } else {
                waiting.join(", ")
            },
            if merge_waiting {
                format!(" (cancelling merge job {})", st.merge_id)
            } else {
                String::new()
            }
        );
        return Ok(t);
    }
    let fd = &st.farm_dir;
    if merge_waiting {
        slurm::scancel(&[st.merge_id.to_string()])?;
        let _ = writeln!(t, "cancelled the waiting merge job {}", st.merge_id);
    }
    let mut after_prepare = Vec::new();
    if !prepare_ok && !to_run.is_empty() {
        state.prepare = slurm::sbatch(&fd.join("prepare.sh"), &[], None)?;
        let _ = writeln!(t, "resubmitted the prepare job: {}", state.prepare);
        after_prepare.push(state.prepare.to_string());
    } else if st.prepare.as_ref().is_some_and(JobInfo::in_flight) {
        after_prepare.push(state.prepare.to_string());
    }
    let mut merge_after = waiting.clone();
    let array = if to_run.is_empty() {
        0
    } else {
        let spec = slurm::array_spec(&to_run);
        let a = slurm::sbatch(&fd.join("piece.sh"), &after_prepare, Some(&spec))?;
        let _ = writeln!(t, "resubmitted pieces {spec} as array {a}");
        merge_after.push(a.to_string());
        a
    };
    let merge = slurm::sbatch(&fd.join("merge.sh"), &merge_after, None)?;
    let _ = writeln!(t, "submitted merge job {merge}");
    state.rounds.push(Round {
        array,
        indices: to_run,
        merge,
    });
    save_state(fd, &state)?;
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plainly_local_paths_are_the_machine_local_ones() {
        assert!(plainly_local(Path::new("/tmp/cache")));
        assert!(plainly_local(Path::new("/dev/shm/x")));
        assert!(!plainly_local(Path::new("/shared/cache")));
        assert!(!plainly_local(Path::new("/tmpfoo/cache")));
    }

    #[test]
    fn the_state_file_round_trips() {
        let s = FarmState {
            format: STATE_FORMAT,
            pipeline: "/w/p.ron".into(),
            cwd: "/w".into(),
            exe: "/w/clothc".into(),
            cache: "/shared/cache".into(),
            pieces: 4,
            spp: 64,
            extra: vec!["--spp".into(), "64".into()],
            partition: Some("debug".into()),
            cpus_per_task: 1,
            prepare: 7,
            rounds: vec![Round {
                array: 8,
                indices: vec![0, 1, 2, 3],
                merge: 9,
            }],
        };
        let d = tempfile::tempdir().unwrap();
        save_state(d.path(), &s).unwrap();
        assert_eq!(read_state(d.path()).unwrap(), s);
        std::fs::write(d.path().join("farm.ron"), "(format: 9)").unwrap();
        assert!(read_state(d.path()).unwrap_err().contains("farm.ron"));
        let e = read_state(&d.path().join("none")).unwrap_err();
        assert!(e.contains("was not farmed from here"), "{e}");
    }
}
