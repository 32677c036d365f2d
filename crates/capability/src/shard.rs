//! Splitting a capability job into disjoint parts that separate processes can
//! compute (a Slurm job array, Kubernetes indexed jobs, GNU parallel), and
//! merging the parts back into the result one run would give.
//!
//! The job is the list of `(case, direction)` pairs in case-major order.
//! Shard `K` of `N` (1-based `K`) takes the pairs whose position `p` in that
//! list has `p mod N = K − 1`: strided, so every shard gets a share of every
//! case. Each pair's limit depends only on the pair (the allocator has no
//! warm start, and a failure pair's search below the intact limit gives the
//! answer of an unbracketed one), so the merged parts equal a single run bit
//! for bit.

use crate::{Capability, CapabilityError, CaseResult, DirectionLimit, FailureCase, LoadModel};
use rayon::prelude::*;

/// Which part of a job to compute: shard `k` of `n`, `1 ≤ k ≤ n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This part, 1-based.
    pub k: usize,
    /// Number of parts.
    pub n: usize,
}

impl Shard {
    /// The whole job as one part.
    pub const WHOLE: Self = Self { k: 1, n: 1 };

    /// Parses `"K/N"`, refusing `K = 0`, `K > N` and anything else.
    pub fn parse(text: &str) -> Result<Self, CapabilityError> {
        let bad = || CapabilityError::Shard(format!("'{text}' is not K/N with 1 ≤ K ≤ N"));
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Self { k, n })
    }

    /// Whether position `p` of the job list belongs to this shard.
    pub fn owns(&self, p: usize) -> bool {
        p % self.n == self.k - 1
    }
}

/// Which search a part comes from, so that parts of a quasi-static and a
/// time-domain job are never merged together.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// The quasi-static search ([`Capability`], ST-0111 Levels 1 and 2).
    #[default]
    Static,
    /// The time-domain search ([`crate::dynamic`], ST-0111 Level 3).
    Dynamic,
}

/// One computed pair of a job.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartEntry {
    /// Index of the case in the job's case list.
    pub case: usize,
    /// Index of the direction in the job's direction list.
    pub direction: usize,
    /// The limit found.
    pub limit: DirectionLimit,
}

/// What one shard computed, with enough of the job to check that parts fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Part {
    /// Which shard this is.
    pub shard: Shard,
    /// The search that computed it.
    #[serde(default)]
    pub level: Level,
    /// The job's case names, in order.
    pub cases: Vec<String>,
    /// The job's directions (°), in order.
    pub directions_deg: Vec<f64>,
    /// The pairs this shard owns.
    pub entries: Vec<PartEntry>,
    /// Results every part of the job carries whole, for its outputs: the
    /// quasi-static limits of every case that bracket a time-domain job.
    /// Empty for a quasi-static job.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reference: Vec<CaseResult>,
}

/// Computes shard `shard` of the job `cases × directions_deg`, in parallel.
///
/// When the job has an intact case (no thruster failed), its limits are
/// found first, in every direction the shard needs (its own intact pairs and
/// the directions of its failure pairs, so a shard may compute an intact
/// limit it does not own), and each failure pair is searched below the
/// intact one ([`Capability::limit_below`]): a level intact does not hold,
/// no failure holds. The answers equal independent searches, so parts still
/// merge to one run's result bit for bit.
pub fn compute<L: LoadModel>(
    analysis: &Capability<L>,
    cases: &[FailureCase],
    directions_deg: &[f64],
    shard: Shard,
) -> Result<Part, CapabilityError> {
    let nd = directions_deg.len();
    let owned: Vec<(usize, usize)> =
        (0..cases.len() * nd).filter(|&p| shard.owns(p)).map(|p| (p / nd, p % nd)).collect();
    let threads = rayon::current_num_threads().max(1) * 4;
    // Contiguous runs of one case share an allocator.
    let solve = |items: &[(usize, usize)], ceiling: &dyn Fn(usize) -> f64| {
        let mut out = Vec::with_capacity(items.len());
        let mut current: Option<(usize, keel_allocation::constrained::Constrained)> = None;
        for &(c, d) in items {
            if current.as_ref().is_none_or(|(cc, _)| *cc != c) {
                current = Some((c, analysis.allocator(&cases[c])?));
            }
            if let Some((_, alloc)) = current.as_mut() {
                out.push(analysis.limit_below(alloc, directions_deg[d], ceiling(d))?);
            }
        }
        Ok::<_, CapabilityError>(out)
    };
    let in_parallel = |items: &[(usize, usize)], ceiling: &(dyn Fn(usize) -> f64 + Sync)| {
        let chunk = items.len().div_ceil(threads).max(1);
        let parts: Vec<Result<Vec<(DirectionLimit, f64)>, CapabilityError>> =
            items.par_chunks(chunk).map(|part| solve(part, ceiling)).collect();
        let mut all = Vec::with_capacity(items.len());
        for p in parts {
            all.extend(p?);
        }
        Ok::<_, CapabilityError>(all)
    };
    let intact = cases.iter().position(|c| c.failed().is_empty());
    // The intact limit and the lowest level it does not hold, per direction.
    let mut base: Vec<Option<(DirectionLimit, f64)>> = vec![None; nd];
    if let Some(i) = intact {
        let mut need = vec![false; nd];
        for &(_, d) in &owned {
            need[d] = true;
        }
        let items: Vec<(usize, usize)> = (0..nd).filter(|&d| need[d]).map(|d| (i, d)).collect();
        for (&(_, d), found) in items.iter().zip(in_parallel(&items, &|_| f64::INFINITY)?) {
            base[d] = Some(found);
        }
    }
    let others: Vec<(usize, usize)> = owned.iter().copied().filter(|&(c, _)| Some(c) != intact).collect();
    let ceiling = |d: usize| base[d].as_ref().map_or(f64::INFINITY, |(_, hi)| *hi);
    let mut rest = in_parallel(&others, &ceiling)?.into_iter();
    let mut entries = Vec::with_capacity(owned.len());
    for &(c, d) in &owned {
        let found = if Some(c) == intact { base[d].clone() } else { rest.next() };
        let (limit, _) = found.ok_or_else(|| CapabilityError::Shard(format!("pair ({c}, {d}) was not computed")))?;
        entries.push(PartEntry { case: c, direction: d, limit });
    }
    Ok(Part {
        shard,
        level: Level::Static,
        cases: cases.iter().map(|c| c.name().to_string()).collect(),
        directions_deg: directions_deg.to_vec(),
        entries,
        reference: Vec::new(),
    })
}

/// Merges the parts of one job into one result per case. Refuses parts of
/// different jobs (cases, directions, `N`, level or reference differ), a missing or repeated
/// shard, and a pair that is missing or computed twice.
pub fn merge(parts: &[Part]) -> Result<Vec<CaseResult>, CapabilityError> {
    let first = parts.first().ok_or_else(|| CapabilityError::Shard("no parts to merge".into()))?;
    let n = first.shard.n;
    let mut seen = vec![false; n];
    for p in parts {
        if p.cases != first.cases
            || p.directions_deg != first.directions_deg
            || p.shard.n != n
            || p.level != first.level
            || p.reference != first.reference
        {
            return Err(CapabilityError::Shard(format!("part {}/{} belongs to another job", p.shard.k, p.shard.n)));
        }
        let k = p.shard.k;
        if k == 0 || k > n || std::mem::replace(&mut seen[k - 1], true) {
            return Err(CapabilityError::Shard(format!("part {k}/{n} is given twice or is out of range")));
        }
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(CapabilityError::Shard(format!("part {}/{n} is missing", k + 1)));
    }
    let nd = first.directions_deg.len();
    let mut slots: Vec<Option<DirectionLimit>> = vec![None; first.cases.len() * nd];
    for e in parts.iter().flat_map(|p| &p.entries) {
        let slot = slots
            .get_mut(e.case * nd + e.direction)
            .filter(|_| e.direction < nd)
            .ok_or_else(|| CapabilityError::Shard(format!("entry ({}, {}) is outside the job", e.case, e.direction)))?;
        if slot.replace(e.limit.clone()).is_some() {
            return Err(CapabilityError::Shard(format!("entry ({}, {}) is computed twice", e.case, e.direction)));
        }
    }
    first
        .cases
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let directions = (0..nd)
                .map(|d| {
                    slots[c * nd + d].clone().ok_or_else(|| {
                        CapabilityError::Shard(format!(
                            "case '{name}' direction {} is missing",
                            first.directions_deg[d]
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(CaseResult { case: name.clone(), directions })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_k_of_n() {
        assert_eq!(Shard::parse("2/5").unwrap(), Shard { k: 2, n: 5 });
        for bad in ["0/3", "4/3", "a/3", "3", "1/0", ""] {
            assert!(matches!(Shard::parse(bad), Err(CapabilityError::Shard(_))), "{bad}");
        }
    }

    #[test]
    fn parts_of_another_level_are_refused() {
        let part = |k, level| Part {
            shard: Shard { k, n: 2 },
            level,
            cases: vec!["intact".into()],
            directions_deg: vec![0.0],
            entries: Vec::new(),
            reference: Vec::new(),
        };
        let e = merge(&[part(1, Level::Static), part(2, Level::Dynamic)]).unwrap_err();
        assert!(matches!(e, CapabilityError::Shard(m) if m.contains("another job")));
        // Control: the same parts at one level pass the job check (and then
        // miss their one entry).
        let e = merge(&[part(1, Level::Dynamic), part(2, Level::Dynamic)]).unwrap_err();
        assert!(matches!(e, CapabilityError::Shard(m) if m.contains("missing")));
        // A part file written before `level` existed reads as static.
        let old = r#"{"shard":{"k":1,"n":1},"cases":[],"directions_deg":[],"entries":[]}"#;
        assert_eq!(serde_json::from_str::<Part>(old).unwrap().level, Level::Static);
    }

    #[test]
    fn shards_are_disjoint_and_cover_the_job() {
        for n in 1..7 {
            for p in 0..50 {
                let owners = (1..=n).filter(|&k| Shard { k, n }.owns(p)).count();
                assert_eq!(owners, 1);
            }
        }
    }
}
