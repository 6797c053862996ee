//! The Slurm commands the farm uses — `sbatch`, `scontrol`, `scancel` — run as plain
//! processes (whatever `PATH` and `SLURM_CONF` say), and what their output means.

use std::path::Path;
use std::process::Command;

/// A job's state as `scontrol -o show job` reports it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobInfo {
    /// `JobState=` (PENDING, RUNNING, COMPLETED, FAILED, CANCELLED, TIMEOUT, …).
    pub state: String,
    /// `Reason=` (`None`, `Dependency`, `DependencyNeverSatisfied`, …).
    pub reason: String,
    /// `ExitCode=` (`code:signal`).
    pub exit: String,
    /// `ArrayTaskId=` for array tasks (one index, or a range such as `1-3` for pending ones).
    pub task: Option<String>,
}

impl JobInfo {
    pub fn in_flight(&self) -> bool {
        matches!(
            self.state.as_str(),
            "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING" | "SUSPENDED" | "REQUEUED"
        )
    }
    pub fn completed(&self) -> bool {
        self.state == "COMPLETED"
    }
}

fn run(cmd: &mut Command, what: &str) -> Result<String, String> {
    let prog = cmd.get_program().to_string_lossy().to_string();
    let o = cmd.output().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!(
                "`{prog}` was not found: is Slurm installed and on PATH? (`clothc farm --dry-run` prints the job scripts without it)"
            )
        } else {
            format!("cannot run `{prog}` ({what}): {e}")
        }
    })?;
    if !o.status.success() {
        return Err(format!(
            "`{prog}` failed ({what}, {}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&o.stdout).to_string())
}

/// `sbatch --parsable [--dependency=afterok:…] [--array=…] SCRIPT`: the job id.
pub fn sbatch(script: &Path, after: &[String], array: Option<&str>) -> Result<u64, String> {
    let mut c = Command::new("sbatch");
    c.arg("--parsable");
    if !after.is_empty() {
        c.arg(format!("--dependency=afterok:{}", after.join(":")));
    }
    if let Some(a) = array {
        c.arg(format!("--array={a}"));
    }
    c.arg(script);
    let out = run(&mut c, &format!("submitting {}", script.display()))?;
    parse_job_id(&out).ok_or_else(|| format!("sbatch printed no job id: {out:?}"))
}

/// The id in `sbatch --parsable`'s output (`ID` or `ID;CLUSTER`).
pub fn parse_job_id(out: &str) -> Option<u64> {
    out.trim().split(';').next()?.trim().parse().ok()
}

/// `scancel ID…`.
pub fn scancel(ids: &[String]) -> Result<(), String> {
    if ids.is_empty() {
        return Ok(());
    }
    run(Command::new("scancel").args(ids), "cancelling").map(|_| ())
}

/// `scontrol -o show job ID`: one record per job or array task; empty when Slurm no longer
/// knows the job (purged after `MinJobAge`).
pub fn show_job(id: u64) -> Result<Vec<JobInfo>, String> {
    let o = Command::new("scontrol")
        .args(["-o", "show", "job", &id.to_string()])
        .output()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                "`scontrol` was not found: is Slurm installed and on PATH?".to_string()
            } else {
                format!("cannot run `scontrol`: {e}")
            }
        })?;
    let err = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        if err.contains("Invalid job id") {
            return Ok(Vec::new());
        }
        return Err(format!("`scontrol show job {id}` failed: {}", err.trim()));
    }
    Ok(parse_show_job(&String::from_utf8_lossy(&o.stdout)))
}

/// Parses `scontrol -o show job` output: one line per record, `Key=Value` words.
pub fn parse_show_job(out: &str) -> Vec<JobInfo> {
    out.lines()
        .filter(|l| l.contains("JobState="))
        .map(|l| {
            let get = |k: &str| {
                l.split_whitespace()
                    .find_map(|w| w.strip_prefix(&format!("{k}=")))
                    .map(str::to_string)
            };
            JobInfo {
                state: get("JobState").unwrap_or_default(),
                reason: get("Reason").unwrap_or_default(),
                exit: get("ExitCode").unwrap_or_default(),
                task: get("ArrayTaskId"),
            }
        })
        .collect()
}

/// Whether an `ArrayTaskId=` value (`3`, `1-3`, `0,2,5-7`, `0-7%2`) holds index `k`.
pub fn task_holds(spec: &str, k: u32) -> bool {
    let spec = spec.split('%').next().unwrap_or("");
    spec.split(',').any(|part| match part.split_once('-') {
        Some((a, b)) => match (a.parse::<u32>(), b.parse::<u32>()) {
            (Ok(a), Ok(b)) => (a..=b).contains(&k),
            _ => false,
        },
        None => part.parse::<u32>() == Ok(k),
    })
}

/// The record of array task `k` among a job array's records.
pub fn task_info(records: &[JobInfo], k: u32) -> Option<&JobInfo> {
    records
        .iter()
        .find(|r| r.task.as_deref().is_some_and(|t| task_holds(t, k)))
}

/// Array indices as an `--array=` value: `0-3`, or `1,3,5`.
pub fn array_spec(indices: &[u32]) -> String {
    let contiguous = indices.windows(2).all(|w| w[1] == w[0] + 1);
    match (indices.first(), indices.last()) {
        (Some(a), Some(b)) if contiguous && indices.len() > 1 => format!("{a}-{b}"),
        _ => indices
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(","),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_scontrol_records() {
        let out = "JobId=14 ArrayJobId=13 ArrayTaskId=1 JobName=clothc-piece-x UserId=root(0) JobState=FAILED Reason=NonZeroExitCode Dependency=(null) ExitCode=1:0 RunTime=00:00:01\n\
                   JobId=13 ArrayJobId=13 ArrayTaskId=2-3 JobName=clothc-piece-x JobState=PENDING Reason=Dependency Dependency=afterok:12(unfulfilled) ExitCode=0:0\n";
        let r = parse_show_job(out);
        assert_eq!(r.len(), 2);
        assert_eq!(
            r[0],
            JobInfo {
                state: "FAILED".into(),
                reason: "NonZeroExitCode".into(),
                exit: "1:0".into(),
                task: Some("1".into())
            }
        );
        assert_eq!(task_info(&r, 3).unwrap().state, "PENDING");
        assert!(task_info(&r, 0).is_none());
        assert!(task_info(&r, 2).unwrap().in_flight());
    }

    #[test]
    fn array_indices_and_ids() {
        assert!(task_holds("0-7%2", 7) && !task_holds("0-7%2", 8));
        assert!(task_holds("0,2,5-7", 6) && !task_holds("0,2,5-7", 3));
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[1, 3]), "1,3");
        assert_eq!(array_spec(&[2]), "2");
        assert_eq!(parse_job_id("42\n"), Some(42));
        assert_eq!(parse_job_id("42;cluster\n"), Some(42));
        assert_eq!(parse_job_id("Submitted"), None);
    }
}
