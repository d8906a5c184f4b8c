//! Sums over parallel blocks folded in block order: the same bits on any thread count.

use super::*;

thread_local! {
    /// Block results of [`ordered_fold`], reused from call to call (no allocation once grown).
    static BLOCK_RESULTS: std::cell::RefCell<Vec<[f64; 2]>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Folds per-block results `blocks` (an indexed parallel iterator over fixed blocks: the
/// lists' chunks or `par_chunks` of a fixed size) with `combine` in block order, on the calling
/// thread. rayon's own `sum`/`reduce` combine in a tree that follows the work stealing, so
/// their f64 sums can differ in the last bits from run to run; this gives the same bits every
/// time, which a resumed run ([`crate::snapshot`]) and the conjugate gradients rely on.
pub(crate) fn ordered_fold(
    blocks: impl IndexedParallelIterator<Item = [f64; 2]>,
    combine: impl Fn([f64; 2], [f64; 2]) -> [f64; 2],
) -> [f64; 2] {
    BLOCK_RESULTS.with(|cell| {
        let mut results = cell.take();
        blocks.collect_into_vec(&mut results);
        let folded = results.iter().copied().fold([0.0; 2], &combine);
        cell.replace(results);
        folded
    })
}

/// [`ordered_fold`] summing one value per block.
pub(crate) fn ordered_sum(blocks: impl IndexedParallelIterator<Item = f64>) -> f64 {
    ordered_fold(blocks.map(|x| [x, 0.0]), |a, b| [a[0] + b[0], 0.0])[0]
}

/// [`ordered_fold`] summing two values per block.
pub(crate) fn ordered_sum2(blocks: impl IndexedParallelIterator<Item = (f64, f64)>) -> (f64, f64) {
    let [a, b] = ordered_fold(blocks.map(|(a, b)| [a, b]), |a, b| {
        [a[0] + b[0], a[1] + b[1]]
    });
    (a, b)
}

/// [`ordered_fold`] of (sum, max) pairs: the error norms of the solvers.
pub(crate) fn ordered_sum_max(
    blocks: impl IndexedParallelIterator<Item = (f64, f32)>,
) -> (f64, f32) {
    let [sum, max] = ordered_fold(blocks.map(|(s, m)| [s, m as f64]), |a, b| {
        [a[0] + b[0], a[1].max(b[1])]
    });
    (sum, max as f32)
}
