//! Shards: a disjoint share of a study's parts, so that N machines together write one dataset.
//!
//! A study's runs are cut into parts of `rows_per_part` consecutive `run_id`s; part `p` holds
//! runs `p * rows_per_part ..` and is computed by shard `p % N`. Part files are named by their
//! global index (`part-NNNNN.parquet`, and `part-NNNNN-r...-n....parquet` for the pieces of a
//! part under way), so the parts of different shards never collide and the union of all shards
//! is exactly the dataset of one unsharded run.
//!
//! `--shard auto` takes the shard from the environment, in this order:
//! `RIDESWEEP_SHARD=K/N`; Slurm job arrays (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`,
//! and `SLURM_ARRAY_TASK_MIN` when the array does not start at 0: task `MIN + K` is shard
//! `K/COUNT`, and an array whose ids are not `MIN..=MAX` with step 1 is refused, since its split
//! cannot be told); Kubernetes Indexed Jobs
//! (`JOB_COMPLETION_INDEX`, with the count in `RIDESWEEP_SHARD_COUNT`, which the Job spec sets
//! to its `completions`).

use std::fmt;
use std::str::FromStr;

use thiserror::Error;

/// One share of a sharded sweep: shard `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0 <= index < count`.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

/// A `--shard` value that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ShardError {
    /// Not of the form `K/N` with `0 <= K < N`.
    #[error("invalid shard `{given}`: expected K/N with 0 <= K < N (e.g. 0/4), or `auto`")]
    Syntax {
        /// What was given.
        given: String,
    },
    /// The variables of `--shard auto` give no shard of their split.
    #[error("--shard auto: {detail}")]
    Environment {
        /// Which variables, their values and what they should be.
        detail: String,
    },
    /// `--shard auto` found no usable environment variables.
    #[error(
        "--shard auto found no shard in the environment: set RIDESWEEP_SHARD=K/N, run as a Slurm array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) or as a Kubernetes Indexed Job (JOB_COMPLETION_INDEX with RIDESWEEP_SHARD_COUNT)"
    )]
    NotInEnvironment,
    /// A Slurm array whose task ids are not one contiguous range from its first id (a stepped
    /// or listed array, or a resubmission of some tasks): the split cannot be told from it.
    #[error(
        "--shard auto: this Slurm array's task ids are not one contiguous range (SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_MAX={max}, SLURM_ARRAY_TASK_COUNT={count}{step}), so the shard of task {id} cannot be told: a stepped or listed array, or a resubmission of some of the tasks (`sbatch --array=1,3`), needs the split written into the job script, e.g. `--shard \"$SLURM_ARRAY_TASK_ID/N\"` with N the number of shards of the whole sweep (or `export RIDESWEEP_SHARD=$SLURM_ARRAY_TASK_ID/N`)"
    )]
    UnevenArray {
        /// `SLURM_ARRAY_TASK_ID`.
        id: u32,
        /// `SLURM_ARRAY_TASK_MIN`.
        min: u32,
        /// `SLURM_ARRAY_TASK_MAX`.
        max: u32,
        /// `SLURM_ARRAY_TASK_COUNT`.
        count: u32,
        /// `, SLURM_ARRAY_TASK_STEP=S` when set and not 1.
        step: String,
    },
    /// An environment variable held something unusable.
    #[error("--shard auto: environment variable {name}={value}: {expected}")]
    BadVariable {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
}

impl Shard {
    /// The unsharded case as a shard: everything.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether part `part_index` belongs to this shard.
    pub fn owns(&self, part_index: u64) -> bool {
        part_index % u64::from(self.count) == u64::from(self.index)
    }

    /// Whether this is the whole study (`0/1`).
    pub fn is_all(&self) -> bool {
        self.count == 1
    }

    /// The manifest file of this shard: `manifest.json` unsharded, else
    /// `manifest-shard-K-of-N.json`.
    pub fn manifest_name(&self) -> String {
        if self.is_all() {
            "manifest.json".to_owned()
        } else {
            format!("manifest-shard-{}-of-{}.json", self.index, self.count)
        }
    }

    /// Reads the shard from the environment (see the module documentation).
    pub fn from_env() -> Result<Shard, ShardError> {
        Self::from_lookup(|name| std::env::var(name).ok())
    }

    /// [`Shard::from_env`] with an explicit variable lookup (for tests).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        if let Some(v) = get("RIDESWEEP_SHARD") {
            return v.parse();
        }
        let num = |name: &'static str, value: String| -> Result<u32, ShardError> {
            value
                .trim()
                .parse::<u32>()
                .map_err(|_| ShardError::BadVariable {
                    name,
                    value,
                    expected: "a non-negative integer",
                })
        };
        if let Some(id) = get("SLURM_ARRAY_TASK_ID") {
            let id = num("SLURM_ARRAY_TASK_ID", id)?;
            let min = match get("SLURM_ARRAY_TASK_MIN") {
                Some(m) => num("SLURM_ARRAY_TASK_MIN", m)?,
                None => 0,
            };
            let count = match get("SLURM_ARRAY_TASK_COUNT") {
                Some(c) => num("SLURM_ARRAY_TASK_COUNT", c)?,
                None => match get("RIDESWEEP_SHARD_COUNT") {
                    Some(c) => num("RIDESWEEP_SHARD_COUNT", c)?,
                    None => {
                        return Err(ShardError::Environment {
                            detail: format!(
                                "SLURM_ARRAY_TASK_ID={id} is set but SLURM_ARRAY_TASK_COUNT is not (Slurm sets both in a task of an array job): run as an array (`sbatch --array=0-N`), or set RIDESWEEP_SHARD=K/N"
                            ),
                        });
                    }
                },
            };
            if count == 0 {
                return Err(ShardError::Environment {
                    detail: "SLURM_ARRAY_TASK_COUNT=0: an array has at least one task".to_owned(),
                });
            }
            let index = id.checked_sub(min).ok_or_else(|| ShardError::Environment {
                detail: format!(
                    "SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}: the Slurm variables are not those of one array (set RIDESWEEP_SHARD=K/N instead)"
                ),
            })?;
            // Task `MIN + K` is shard `K/COUNT` only when the ids are `MIN..=MAX` with step 1.
            let max = match get("SLURM_ARRAY_TASK_MAX") {
                Some(m) => Some(num("SLURM_ARRAY_TASK_MAX", m)?),
                None => None,
            };
            let step = match get("SLURM_ARRAY_TASK_STEP") {
                Some(s) => num("SLURM_ARRAY_TASK_STEP", s)?,
                None => 1,
            };
            let contiguous =
                max.is_none_or(|max| max.checked_sub(min).map(|d| d + 1) == Some(count));
            if step != 1 || !contiguous {
                return Err(ShardError::UnevenArray {
                    id,
                    min,
                    max: max.unwrap_or(id),
                    count,
                    step: if step == 1 {
                        String::new()
                    } else {
                        format!(", SLURM_ARRAY_TASK_STEP={step}")
                    },
                });
            }
            if index >= count {
                let min_words = match get("SLURM_ARRAY_TASK_MIN") {
                    Some(_) => format!("SLURM_ARRAY_TASK_MIN={min}"),
                    None => "SLURM_ARRAY_TASK_MIN unset, so 0".to_owned(),
                };
                let min_words = match max {
                    Some(max) => format!("{min_words}, SLURM_ARRAY_TASK_MAX={max}"),
                    None => min_words,
                };
                return Err(ShardError::Environment {
                    detail: format!(
                        "SLURM_ARRAY_TASK_ID={id} ({min_words}) is task {index} of an array of SLURM_ARRAY_TASK_COUNT={count}, which has tasks 0 to {}: the Slurm variables are not those of one array (set RIDESWEEP_SHARD=K/N instead)",
                        count - 1
                    ),
                });
            }
            return Self::checked(index, count, format!("{index}/{count}"));
        }
        if let Some(idx) = get("JOB_COMPLETION_INDEX") {
            let index = num("JOB_COMPLETION_INDEX", idx)?;
            let count = match get("RIDESWEEP_SHARD_COUNT") {
                Some(c) => num("RIDESWEEP_SHARD_COUNT", c)?,
                None => {
                    return Err(ShardError::Environment {
                        detail: format!(
                            "JOB_COMPLETION_INDEX={index} is set but RIDESWEEP_SHARD_COUNT is not: set it to the number of completions of the Indexed Job (see the README's Kubernetes example)"
                        ),
                    });
                }
            };
            if count == 0 || index >= count {
                return Err(ShardError::Environment {
                    detail: format!(
                        "JOB_COMPLETION_INDEX={index} is not below RIDESWEEP_SHARD_COUNT={count}: set RIDESWEEP_SHARD_COUNT to the number of completions of the Indexed Job"
                    ),
                });
            }
            return Self::checked(index, count, format!("{index}/{count}"));
        }
        Err(ShardError::NotInEnvironment)
    }

    fn checked(index: u32, count: u32, given: String) -> Result<Shard, ShardError> {
        if count == 0 || index >= count {
            return Err(ShardError::Syntax { given });
        }
        Ok(Shard { index, count })
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ShardError::Syntax {
            given: s.to_owned(),
        };
        let (k, n) = s.trim().split_once('/').ok_or_else(bad)?;
        let k: u32 = k.trim().parse().map_err(|_| bad())?;
        let n: u32 = n.trim().parse().map_err(|_| bad())?;
        Self::checked(k, n, s.to_owned())
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn parses_k_of_n_and_refuses_nonsense() {
        assert_eq!(
            "1/3".parse::<Shard>().unwrap(),
            Shard { index: 1, count: 3 }
        );
        for bad in ["3/3", "0/0", "1", "a/b", "-1/2", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn shards_partition_the_parts() {
        let shards: Vec<Shard> = (0..3).map(|index| Shard { index, count: 3 }).collect();
        for p in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.owns(p)).count(), 1);
        }
        assert!((0..100).all(|p| Shard::ALL.owns(p)));
    }

    #[test]
    fn auto_reads_slurm_and_kubernetes() {
        let s = Shard::from_lookup(env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
        ]));
        assert_eq!(s.unwrap(), Shard { index: 2, count: 4 });
        // `--array=3-6`, as Slurm describes it.
        let s = Shard::from_lookup(env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_STEP", "1"),
        ]));
        assert_eq!(s.unwrap(), Shard { index: 2, count: 4 });
        // A stepped array (`0-6:2`: task 2 was run as shard 2/4, tasks 4 and 6 failed), a list
        // (`0,2,5`) and a resubmission of some tasks (`1,3`: task 1 was run as 0/2) are refused
        // (reported by a Slurm review).
        for (id, min, max, count, step) in [
            ("2", "0", "6", "4", "2"),
            ("5", "0", "5", "3", "1"),
            ("1", "1", "3", "2", "2"),
        ] {
            let e = Shard::from_lookup(env(&[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", count),
                ("SLURM_ARRAY_TASK_MIN", min),
                ("SLURM_ARRAY_TASK_MAX", max),
                ("SLURM_ARRAY_TASK_STEP", step),
            ]))
            .unwrap_err();
            assert!(matches!(e, ShardError::UnevenArray { .. }), "{e}");
            assert!(
                e.to_string().contains("--shard \"$SLURM_ARRAY_TASK_ID/N\""),
                "{e}"
            );
        }
        let k = Shard::from_lookup(env(&[
            ("JOB_COMPLETION_INDEX", "0"),
            ("RIDESWEEP_SHARD_COUNT", "2"),
        ]));
        assert_eq!(k.unwrap(), Shard { index: 0, count: 2 });
        assert_eq!(
            Shard::from_lookup(env(&[])),
            Err(ShardError::NotInEnvironment)
        );
        // Variables that give no shard name themselves (they said "invalid shard `5/3`", or
        // "RIDESWEEP_SHARD_COUNT=: the number of completions").
        let e = Shard::from_lookup(env(&[("JOB_COMPLETION_INDEX", "0")])).unwrap_err();
        assert!(
            e.to_string().contains("RIDESWEEP_SHARD_COUNT is not"),
            "{e}"
        );
        let e = Shard::from_lookup(env(&[
            ("JOB_COMPLETION_INDEX", "2"),
            ("RIDESWEEP_SHARD_COUNT", "2"),
        ]))
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("JOB_COMPLETION_INDEX=2 is not below RIDESWEEP_SHARD_COUNT=2"),
            "{e}"
        );
        let e = Shard::from_lookup(env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]))
        .unwrap_err();
        assert!(
            e.to_string().contains("SLURM_ARRAY_TASK_ID=5 (SLURM_ARRAY_TASK_MIN unset, so 0) is task 5 of an array of SLURM_ARRAY_TASK_COUNT=3"),
            "{e}"
        );
        let e = Shard::from_lookup(env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
        ]))
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("SLURM_ARRAY_TASK_ID=4 (SLURM_ARRAY_TASK_MIN=0, SLURM_ARRAY_TASK_MAX=2)"),
            "{e}"
        );
        for (vars, says) in [
            (
                &[("SLURM_ARRAY_TASK_ID", "1")][..],
                "SLURM_ARRAY_TASK_ID=1 is set but SLURM_ARRAY_TASK_COUNT is not",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "1"),
                    ("SLURM_ARRAY_TASK_COUNT", "0"),
                ][..],
                "SLURM_ARRAY_TASK_COUNT=0: an array has at least one task",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "1"),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                    ("SLURM_ARRAY_TASK_MIN", "2"),
                ][..],
                "SLURM_ARRAY_TASK_ID=1 is below SLURM_ARRAY_TASK_MIN=2",
            ),
        ] {
            let e = Shard::from_lookup(env(vars)).unwrap_err();
            assert!(e.to_string().contains(says), "{e}");
        }
        let o = Shard::from_lookup(env(&[
            ("RIDESWEEP_SHARD", "1/2"),
            ("JOB_COMPLETION_INDEX", "0"),
        ]));
        assert_eq!(o.unwrap(), Shard { index: 1, count: 2 });
    }
}
