//! The measured → model mode assignment: an order-preserving dynamic programme over ln² frequency ratios, with a
//! cost for skipping a model mode (none for a mode the others' response masks), optional entries (aliases, chain lines, unexplained-line slots) that cost
//! nothing when left unmatched, and an extra cost per entry. Pure combinatorics on frequency lists; the forward
//! model ([`super::forward`]) decides which entries exist.

/// Measured-mode → model-mode assignment, per record.
pub type Matching = Vec<Vec<usize>>;

/// Cost of leaving a model mode below the highest matched one without a measured counterpart, in units of
/// ln²(ratio): skipping one mode costs as much as a 1.65× frequency error. Without it a soft model with a dense
/// spectrum could "slide" its modes under the measured ones.
const SKIP_COST: f64 = 0.25;

/// Order-preserving assignment of measured frequencies to model frequencies minimising Σ ln²(ratio) plus
/// [`SKIP_COST`] per skipped model mode.
pub fn match_modes(measured_hz: &[f64], model_hz: &[f64]) -> Vec<usize> {
    match_modes_optional(measured_hz, model_hz, &[])
}

/// Extra cost of matching a measured mode to an alias rather than a mode (in ln² units, a 2 % frequency error):
/// a measured line is taken for an alias only when no mode of the model is near it.
const ALIAS_COST: f64 = 4e-4;

/// [`match_modes`] where model entries flagged in `optional` (aliases, in any order) cost nothing when skipped and
/// [`ALIAS_COST`] when matched; the entries are matched in ascending frequency and the indices returned are the
/// entries' own.
pub fn match_modes_optional(measured_hz: &[f64], model_hz: &[f64], optional: &[bool]) -> Vec<usize> {
    match_modes_costed(measured_hz, model_hz, optional, &[])
}

/// [`match_modes_optional`] with an extra matching cost per model entry (ln² units; missing = 0).
pub fn match_modes_costed(measured_hz: &[f64], model_hz: &[f64], optional: &[bool], extra: &[f64]) -> Vec<usize> {
    match_modes_masked(measured_hz, model_hz, optional, extra, &[])
}

/// [`match_modes_costed`] where model modes flagged in `masked` (modes whose own peak the others' response covers,
/// so that no record can show them as a peak of their own) cost nothing when skipped; matched, they cost what a mode
/// costs.
pub fn match_modes_masked(
    measured_hz: &[f64],
    model_hz: &[f64],
    optional: &[bool],
    extra: &[f64],
    masked: &[bool],
) -> Vec<usize> {
    let mut order: Vec<usize> = (0..model_hz.len()).collect();
    order.sort_by(|&a, &b| model_hz[a].total_cmp(&model_hz[b]));
    let sorted: Vec<f64> = order.iter().map(|&i| model_hz[i]).collect();
    let opt: Vec<bool> = order.iter().map(|&i| optional.get(i).copied().unwrap_or(false)).collect();
    let ext: Vec<f64> = order.iter().map(|&i| extra.get(i).copied().unwrap_or(0.0)).collect();
    let free: Vec<bool> = order.iter().map(|&i| masked.get(i).copied().unwrap_or(false)).collect();
    match_sorted(measured_hz, &sorted, &opt, &ext, &free).into_iter().map(|j| order[j]).collect()
}

fn match_sorted(
    measured_hz: &[f64],
    model_hz: &[f64],
    optional: &[bool],
    extra: &[f64],
    masked: &[bool],
) -> Vec<usize> {
    let flag = |v: &[bool], j: usize| v.get(j).copied().unwrap_or(false);
    let skip = |j: usize| if flag(optional, j) || flag(masked, j) { 0.0 } else { SKIP_COST };
    let skips = |a: usize, b: usize| (a..b).map(skip).sum::<f64>();
    let (n, m) = (measured_hz.len(), model_hz.len());
    if n == 0 {
        return Vec::new();
    }
    if m < n {
        // fewer model modes than measured (cannot happen with the solver's margin): nearest, possibly shared
        return measured_hz
            .iter()
            .map(|f| {
                (0..m)
                    .min_by(|&a, &b| (model_hz[a] / f).ln().abs().total_cmp(&(model_hz[b] / f).ln().abs()))
                    .unwrap_or(0)
            })
            .collect();
    }
    let d = |i: usize, j: usize| {
        (model_hz[j] / measured_hz[i]).ln().powi(2)
            + if optional.get(j).copied().unwrap_or(false) { ALIAS_COST } else { 0.0 }
            + extra.get(j).copied().unwrap_or(0.0)
    };
    let inf = f64::INFINITY;
    // cost[i][j]: best cost with measured i on model j (measured 0..i matched, skips below j counted)
    let mut cost = vec![vec![inf; m]; n];
    let mut from = vec![vec![0usize; m]; n];
    for (j, c) in cost[0].iter_mut().enumerate() {
        *c = d(0, j) + skips(0, j);
    }
    for i in 1..n {
        for j in i..m {
            let mut best = inf;
            let mut arg = 0;
            for (jp, &prev) in cost[i - 1].iter().enumerate().take(j).skip(i - 1) {
                let c = prev + skips(jp + 1, j);
                if c < best {
                    best = c;
                    arg = jp;
                }
            }
            cost[i][j] = best + d(i, j);
            from[i][j] = arg;
        }
    }
    let mut j = (0..m).min_by(|&a, &b| cost[n - 1][a].total_cmp(&cost[n - 1][b])).unwrap_or(0);
    let mut out = vec![0; n];
    for i in (0..n).rev() {
        out[i] = j;
        if i > 0 {
            j = from[i][j];
        }
    }
    out
}

/// Relative spread within which one mode seen by different hits of a configuration is pooled (see [`pool_modes`]).
pub const POOL_REL: f64 = 0.01;

/// Pools the measured modes of records that see the same modes (hits of one configuration): every record's modes as
/// `(frequency [Hz], standard deviation [Hz])`, ascending. Returns the pooled frequencies (ascending: a mode of one
/// record closer than `sigmas` combined standard deviations to the previous pooled mode joins it) and, per record,
/// the pool entry of each of its modes — or `None` for a record two of whose own modes fell into one entry. A mode
/// of a record that has none in the current entry also joins it within [`POOL_REL`] of the entry's first frequency:
/// the same mode seen by two hits may differ by more than its stated uncertainty (a soft and a hard hit, a short
/// decay's bias), and two entries would force the hits' one mode onto two model modes, one of them far away.
pub fn pool_modes(records: &[Vec<(f64, f64)>], sigmas: f64) -> (Vec<f64>, Vec<Option<Vec<usize>>>) {
    let mut all: Vec<(f64, f64, usize, usize)> = Vec::new();
    for (q, modes) in records.iter().enumerate() {
        all.extend(modes.iter().enumerate().map(|(i, &(f, s))| (f, s, q, i)));
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
    let mut pool: Vec<f64> = Vec::new();
    let mut entries: Vec<Vec<usize>> = records.iter().map(|m| vec![usize::MAX; m.len()]).collect();
    let mut last: Option<(f64, f64)> = None;
    let mut members: Vec<usize> = Vec::new(); // records in the current entry
    for &(f, s, q, i) in &all {
        let close = last.is_some_and(|(lf, ls)| (f - lf).abs() <= sigmas * s.hypot(ls));
        let same_mode = pool.last().is_some_and(|&p| !members.contains(&q) && (f / p - 1.0).abs() <= POOL_REL);
        if !(close || same_mode) {
            pool.push(f);
            members.clear();
        }
        members.push(q);
        last = Some((f, s));
        entries[q][i] = pool.len() - 1;
    }
    let entries = entries
        .into_iter()
        .map(|e| {
            let distinct = e.windows(2).all(|w| w[0] < w[1]);
            distinct.then_some(e)
        })
        .collect();
    (pool, entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_mode_of_two_hits_is_one_entry_beyond_its_sigma() {
        // eighth blind run, control 2352252157290240694, L/D 3.81: the hard and the soft hit put mode 1 at 2184.0
        // and 2179.5 Hz (7.4 combined sigma apart); as two entries the soft hit's line went to model mode 2 at 13 kHz
        let (pool, entries) = pool_modes(&[vec![(2184.02, 0.53)], vec![(2179.55, 0.53)]], 3.0);
        assert_eq!(pool.len(), 1, "{pool:?}");
        assert_eq!(entries, vec![Some(vec![0]), Some(vec![0])]);
        // two modes of one record 0.5 % apart stay two entries, and a second hit's lines pool with each
        let (pool, entries) =
            pool_modes(&[vec![(1000.0, 0.1), (1005.0, 0.1)], vec![(1000.1, 0.1), (1005.1, 0.1)]], 3.0);
        assert_eq!(pool.len(), 2, "{pool:?}");
        assert_eq!(entries, vec![Some(vec![0, 1]), Some(vec![0, 1])]);
    }

    #[test]
    fn an_unexplained_line_slot_takes_the_extra_line_not_a_distant_alias() {
        // model: mode 1 at 1000 Hz, an alias at 2500 Hz; measured: mode 1 and a fixture line at 2349 Hz with its own
        // unexplained-line slot (optional, small cost): the line goes to its slot, not to the alias 6 % away
        let model = [1000.0, 2500.0, 2349.0];
        let optional = [false, true, true];
        let extra = [0.0, 0.0, 1e-5];
        assert_eq!(match_modes_costed(&[1001.0, 2349.0], &model, &optional, &extra), vec![0, 2]);
        // with a mode of the model right at the line, the mode wins
        let model = [1000.0, 2349.5, 2349.0];
        assert_eq!(match_modes_costed(&[1001.0, 2349.0], &model, &[false, false, true], &extra), vec![0, 1]);
    }

    #[test]
    fn matching_prefers_order_and_skips_unobserved_modes() {
        assert_eq!(match_modes(&[100.0, 600.0], &[101.0, 590.0, 1700.0]), vec![0, 1]);
        // mode 2 unobserved (sensor at a node): the third model mode takes the 1700 Hz peak
        assert_eq!(match_modes(&[100.0, 1690.0], &[101.0, 590.0, 1700.0]), vec![0, 2]);
        // a dense soft model cannot slide a measured mode up past several of its modes (skipping two modes costs
        // 0.5: 950 Hz wins over the exact 1000 Hz three modes up, and over 600 Hz one skip up, 0.5026 < 0.5109;
        // with 900 Hz instead of 950 Hz the two would tie at 0.511 by the definition of SKIP_COST)
        assert_eq!(match_modes(&[1000.0], &[300.0, 600.0, 950.0, 1000.0]), vec![2]);
        assert_eq!(match_modes(&[1000.0], &[300.0, 650.0, 950.0, 1000.0]), vec![1]);
    }

    #[test]
    fn pooled_hits_share_their_modes() {
        // hit 1 shows 716.9 and 1632.7 Hz, hit 2 only 717.0 Hz: one pool of two modes, hit 2's mode is hit 1's first
        let (pool, entries) = pool_modes(&[vec![(716.9, 0.25), (1632.7, 0.64)], vec![(717.0, 0.42)]], 3.0);
        assert_eq!(pool, vec![716.9, 1632.7]);
        assert_eq!(entries, vec![Some(vec![0, 1]), Some(vec![0])]);
        // from two hits, 5σ apart but within POOL_REL they are one mode (the eighth freeze kept them two); 2 % apart
        // they are two; a record with two modes inside one entry keeps its own matching
        let (pool, entries) = pool_modes(&[vec![(700.0, 0.1)], vec![(700.5, 0.1)]], 3.0);
        assert_eq!((pool.len(), entries), (1, vec![Some(vec![0]), Some(vec![0])]));
        let (pool, entries) = pool_modes(&[vec![(700.0, 0.1)], vec![(714.0, 0.1)]], 3.0);
        assert_eq!((pool.len(), entries), (2, vec![Some(vec![0]), Some(vec![1])]));
        let (_, entries) = pool_modes(&[vec![(700.0, 0.5), (700.6, 0.5)], vec![(700.3, 0.5)]], 3.0);
        assert_eq!(entries[0], None);
    }

    #[test]
    fn a_masked_mode_is_skipped_for_free_and_matched_at_no_extra_cost() {
        // model: a weak mode at 647 Hz under the skirt of a strong one at 710 Hz; measured: one peak at 717 Hz. As a
        // mode that should show, skipping 647 Hz costs more (0.25) than matching it 10 % off (0.0106); masked, the
        // peak goes to 710 Hz
        let model = [646.7, 710.1, 1635.5];
        assert_eq!(match_modes(&[717.0], &model), vec![0]);
        assert_eq!(match_modes_masked(&[717.0], &model, &[], &[], &[true, false, false]), vec![1]);
        // a measured peak right at the masked mode still takes it (no alias cost: it is a mode)
        assert_eq!(match_modes_masked(&[647.0, 712.0], &model, &[], &[], &[true, false, false]), vec![0, 1]);
    }
}
