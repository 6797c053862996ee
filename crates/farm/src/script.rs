//! The job scripts of a farmed pipeline: plain bash with `#SBATCH` lines, each running one
//! `clothc run` with absolute paths, so any node that sees the same files can run it.

use std::path::Path;

/// What every job script needs.
#[derive(Clone, Debug)]
pub struct ScriptContext<'a> {
    /// The clothc executable (absolute).
    pub exe: &'a Path,
    /// The pipeline file (absolute).
    pub pipeline: &'a Path,
    /// The shared stage cache (absolute).
    pub cache: &'a Path,
    /// The working directory of the jobs (absolute).
    pub cwd: &'a Path,
    /// Where the scripts and logs go (absolute).
    pub farm_dir: &'a Path,
    /// The pipeline's name (for job names).
    pub name: &'a str,
    pub pieces: u32,
    pub partition: Option<&'a str>,
    pub cpus_per_task: u32,
    /// Extra `clothc run` options every job passes (`--spp N`, `--quality Q`).
    pub extra: &'a [String],
}

/// A string as one single-quoted shell word.
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn q(p: &Path) -> String {
    shell_quote(&p.to_string_lossy())
}

fn header(c: &ScriptContext, job: &str, log: &str, comment: &str) -> String {
    let mut s = String::from("#!/bin/bash\n");
    s += &format!("#SBATCH --job-name=clothc-{job}-{}\n", c.name);
    s += &format!(
        "#SBATCH --output={}\n",
        q(&c.farm_dir.join("logs").join(log))
    );
    s += &format!("#SBATCH --cpus-per-task={}\n", c.cpus_per_task);
    if let Some(p) = c.partition {
        s += &format!("#SBATCH --partition={}\n", shell_quote(p));
    }
    s += &format!("# {comment}\n");
    s += "set -eu\n";
    s += &format!("cd {}\n", q(c.cwd));
    s
}

fn run_line(c: &ScriptContext, what: &str, threads: &str) -> String {
    let mut s = format!(
        "exec {} run {} --cache {} {what} --threads {threads}",
        q(c.exe),
        q(c.pipeline),
        q(c.cache)
    );
    for e in c.extra {
        s += " ";
        s += &shell_quote(e);
    }
    s + "\n"
}

/// `prepare.sh`: compile and precompute into the shared cache.
pub fn prepare(c: &ScriptContext) -> String {
    header(
        c,
        "prepare",
        "prepare-%j.log",
        "clothc farm: compile and precompute what the scene needs into the shared cache.",
    ) + &run_line(c, "--prepare", &c.cpus_per_task.to_string())
}

/// `piece.sh`: one array task renders the piece of its index (`sbatch --array=…`).
pub fn piece(c: &ScriptContext) -> String {
    header(
        c,
        "piece",
        "piece-%a-%A.log",
        &format!(
            "clothc farm: array task K renders piece K of {} (sbatch --array picks K).",
            c.pieces
        ),
    ) + &run_line(
        c,
        &format!("--piece \"$SLURM_ARRAY_TASK_ID/{}\"", c.pieces),
        &c.cpus_per_task.to_string(),
    )
}

/// `merge.sh`: merges the pieces into the image, the report and the timings.
pub fn merge(c: &ScriptContext) -> String {
    header(
        c,
        "merge",
        "merge-%j.log",
        "clothc farm: merge the pieces into the image (bit for bit the single-process render).",
    ) + &run_line(c, &format!("--merge-pieces {}", c.pieces), "1")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_what_the_shell_would_split() {
        assert_eq!(shell_quote("/a/b.ron"), "/a/b.ron");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote("$HOME"), "'$HOME'");
        assert_eq!(shell_quote(""), "''");
    }

    #[test]
    fn scripts_run_clothc_with_absolute_paths() {
        let extra = vec!["--spp".to_string(), "64".to_string()];
        let c = ScriptContext {
            exe: Path::new("/opt/clothc"),
            pipeline: Path::new("/w/my lamp.ron"),
            cache: Path::new("/shared/cache"),
            cwd: Path::new("/w"),
            farm_dir: Path::new("/w/out/farm"),
            name: "lamp",
            pieces: 4,
            partition: Some("gpu"),
            cpus_per_task: 2,
            extra: &extra,
        };
        let p = piece(&c);
        assert!(
            p.starts_with("#!/bin/bash\n#SBATCH --job-name=clothc-piece-lamp\n"),
            "{p}"
        );
        assert!(p.contains("#SBATCH --partition=gpu\n"));
        assert!(p.contains("#SBATCH --output=/w/out/farm/logs/piece-%a-%A.log\n"));
        assert!(p.ends_with(
            "exec /opt/clothc run '/w/my lamp.ron' --cache /shared/cache --piece \"$SLURM_ARRAY_TASK_ID/4\" --threads 2 --spp 64\n"
        ), "{p}");
        assert!(prepare(&c).contains(" --prepare --threads 2 --spp 64\n"));
        assert!(merge(&c).contains(" --merge-pieces 4 --threads 1 --spp 64\n"));
    }
}
