//! `--shard I/N` and `--shard auto`: which part of a batch this process runs.
//!
//! `auto` reads a Slurm job array (`SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_COUNT`, the
//! array being numbered from 0) or a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` with
//! `GRASPBENCH_SHARD_COUNT`, which the Job manifest sets to its `completions`).

use anyhow::{Context, anyhow, bail};

/// Parses `I/N` (0 <= I < N) or resolves `auto` from the environment.
pub fn resolve_shard(spec: Option<&str>) -> anyhow::Result<Option<(usize, usize)>> {
    resolve_with(spec, &|k| std::env::var(k).ok())
}

fn resolve_with(spec: Option<&str>, env: &dyn Fn(&str) -> Option<String>) -> anyhow::Result<Option<(usize, usize)>> {
    let Some(spec) = spec else { return Ok(None) };
    if spec == "auto" {
        let pairs =
            [("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"), ("JOB_COMPLETION_INDEX", "GRASPBENCH_SHARD_COUNT")];
        for (index_var, count_var) in pairs {
            if let Some(index) = env(index_var) {
                let count =
                    env(count_var).ok_or_else(|| anyhow!("--shard auto: {index_var} is set but {count_var} is not"))?;
                let i: usize = index
                    .trim()
                    .parse()
                    .with_context(|| format!("--shard auto: {index_var}={index} is not an index"))?;
                let n: usize = count
                    .trim()
                    .parse()
                    .with_context(|| format!("--shard auto: {count_var}={count} is not a count"))?;
                return check(i, n).map(Some);
            }
        }
        bail!("--shard auto: found neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX in the environment");
    }
    let (i, n) = spec.split_once('/').ok_or_else(|| anyhow!("--shard: expected I/N or auto, got `{spec}`"))?;
    let i: usize = i.trim().parse().with_context(|| format!("--shard: `{i}` is not an index"))?;
    let n: usize = n.trim().parse().with_context(|| format!("--shard: `{n}` is not a count"))?;
    check(i, n).map(Some)
}

fn check(i: usize, n: usize) -> anyhow::Result<(usize, usize)> {
    if n == 0 || i >= n {
        bail!("--shard: expected 0 <= I < N, got {i}/{n}");
    }
    Ok((i, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_explicit_and_auto_shards() {
        let none = |_: &str| None;
        assert_eq!(resolve_with(Some("1/3"), &none).unwrap(), Some((1, 3)));
        assert!(resolve_with(Some("3/3"), &none).is_err());
        assert!(resolve_with(Some("x"), &none).is_err());
        assert!(resolve_with(Some("auto"), &none).is_err());
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("2".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            _ => None,
        };
        assert_eq!(resolve_with(Some("auto"), &slurm).unwrap(), Some((2, 4)));
        let k8s = |k: &str| match k {
            "JOB_COMPLETION_INDEX" => Some("0".to_string()),
            "GRASPBENCH_SHARD_COUNT" => Some("5".to_string()),
            _ => None,
        };
        assert_eq!(resolve_with(Some("auto"), &k8s).unwrap(), Some((0, 5)));
    }
}
