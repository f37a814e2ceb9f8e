//! Splitting a render's iterations into parts for job arrays: `--part K/N` and the index
//! a scheduler hands a task (Slurm job arrays, Kubernetes Indexed Jobs).

use std::ops::Range;

/// Global iterations of part `k` of `n` of a budget of `total`: contiguous ranges in
/// order, whose sizes differ by at most one (part k starts at floor(k total / n)).
///
/// # Errors
/// `n` is zero, `k` is not below `n`, or there are more parts than iterations.
pub fn part_range(total: u64, k: u64, n: u64) -> Result<Range<u64>, String> {
    if n == 0 {
        return Err("the number of parts must be at least 1".into());
    }
    if k >= n {
        return Err(format!(
            "part {k} of {n} does not exist (parts are 0 to {})",
            n - 1
        ));
    }
    if n > total {
        return Err(format!(
            "{n} parts of {total} iterations: more parts than iterations"
        ));
    }
    let start = |k: u64| ((k as u128 * total as u128) / n as u128) as u64;
    Ok(start(k)..start(k + 1))
}

/// Which part a process renders: given, or read from the scheduler's environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartSpec {
    /// `--part K/N`.
    Index { k: u64, n: u64 },
    /// `--part auto`: [`auto_part`].
    Auto,
}

impl PartSpec {
    /// Parses `K/N` or `auto`.
    pub fn parse(s: &str) -> Result<PartSpec, String> {
        if s.trim() == "auto" {
            return Ok(PartSpec::Auto);
        }
        let bad = || {
            format!(
                "'{}' is not K/N (part K of N, K from 0) or auto",
                crate::error::quote(s)
            )
        };
        let (k, n) = s.trim().split_once('/').ok_or_else(bad)?;
        let k = k.trim().parse().map_err(|_| bad())?;
        let n = n.trim().parse().map_err(|_| bad())?;
        Ok(PartSpec::Index { k, n })
    }
}

/// The part `(k, n)` of a task from its scheduler's environment (`env` looks a variable
/// up; `parts` is `--parts N`):
/// - Slurm job arrays: `SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN` (0 if unset, so
///   `--array=1-4` works too), of `SLURM_ARRAY_TASK_COUNT` (or `parts`; both given must
///   agree).
/// - Kubernetes Indexed Jobs: `JOB_COMPLETION_INDEX`, of `parts` (required: the index
///   alone does not say how many there are).
pub fn auto_part(
    env: &dyn Fn(&str) -> Option<String>,
    parts: Option<u64>,
) -> Result<(u64, u64), String> {
    let number = |name: &str| -> Result<Option<u64>, String> {
        match env(name) {
            None => Ok(None),
            Some(v) => v.trim().parse().map(Some).map_err(|_| {
                format!(
                    "{name}='{}' is not a non-negative integer",
                    crate::error::quote(&v)
                )
            }),
        }
    };
    if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let k = id.checked_sub(min).ok_or_else(|| {
            format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")
        })?;
        let n =
            match (number("SLURM_ARRAY_TASK_COUNT")?, parts) {
                (Some(c), Some(p)) if c != p => {
                    return Err(format!(
                        "--parts {p} disagrees with SLURM_ARRAY_TASK_COUNT {c}"
                    ))
                }
                (Some(c), _) => c,
                (None, Some(p)) => p,
                (None, None) => return Err(
                    "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor --parts N"
                        .into(),
                ),
            };
        return Ok((k, n));
    }
    if let Some(k) = number("JOB_COMPLETION_INDEX")? {
        let n =
            parts.ok_or("JOB_COMPLETION_INDEX is set: give the number of parts with --parts N")?;
        return Ok((k, n));
    }
    Err("--part auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parts tile the budget in order, with sizes differing by at most one.
    #[test]
    fn parts_tile_the_budget() {
        for total in [1u64, 2, 7, 14, 100, 1001] {
            for n in 1..=total.min(13) {
                let ranges: Vec<_> = (0..n).map(|k| part_range(total, k, n).unwrap()).collect();
                assert_eq!(ranges[0].start, 0);
                assert_eq!(ranges.last().unwrap().end, total);
                assert!(ranges.windows(2).all(|w| w[0].end == w[1].start));
                let sizes: Vec<u64> = ranges.iter().map(|r| r.end - r.start).collect();
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(hi - lo <= 1 && *lo >= 1, "{total} / {n}: {sizes:?}");
            }
        }
        assert_eq!(part_range(10, 1, 4).unwrap(), 2..5);
        assert!(part_range(10, 4, 4).is_err());
        assert!(part_range(10, 0, 0).is_err());
        assert!(part_range(3, 0, 4).is_err());
        assert_eq!(part_range(u64::MAX, 1, 2).unwrap().end, u64::MAX);
    }

    #[test]
    fn specs_parse() {
        assert_eq!(
            PartSpec::parse("2/7").unwrap(),
            PartSpec::Index { k: 2, n: 7 }
        );
        assert_eq!(PartSpec::parse("auto").unwrap(), PartSpec::Auto);
        for bad in ["", "2", "a/b", "2/", "-1/3", "1/2/3"] {
            assert!(PartSpec::parse(bad).is_err(), "{bad}");
        }
    }

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    /// The index mapping of Slurm job arrays and Kubernetes Indexed Jobs, without either.
    #[test]
    fn scheduler_indices_map_to_parts() {
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(auto_part(&env(&slurm), None).unwrap(), (2, 4));
        assert_eq!(auto_part(&env(&slurm), Some(4)).unwrap(), (2, 4));
        assert!(auto_part(&env(&slurm), Some(5)).is_err());
        // --array=1-4: the task ids start at 1.
        let one_based = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(auto_part(&env(&one_based), None).unwrap(), (0, 4));
        let k8s = [("JOB_COMPLETION_INDEX", "3")];
        assert_eq!(auto_part(&env(&k8s), Some(4)).unwrap(), (3, 4));
        assert!(auto_part(&env(&k8s), None).unwrap_err().contains("--parts"));
        assert!(auto_part(&env(&[]), Some(4))
            .unwrap_err()
            .contains("neither"));
        let bad = [("JOB_COMPLETION_INDEX", "x")];
        assert!(auto_part(&env(&bad), Some(4)).is_err());
    }
}
