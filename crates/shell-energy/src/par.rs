//! Deterministic data parallelism over elements.
//!
//! Elements are evaluated in parallel (rayon on native targets, sequentially
//! on wasm32), but results are always combined in element order, so the
//! output has the same bits whatever the number of threads.

/// Chunk size for fixed-boundary partial sums.
const SUM_CHUNK: usize = 1024;

/// Smallest number of elements one parallel task takes (keeps the
/// scheduling overhead small against per-element work of ~100 ns).
const MIN_TASK: usize = 256;

/// `[f(0), f(1), ..., f(n-1)]`, evaluated in parallel, in order.
pub(crate) fn map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    map_grained(n, MIN_TASK, f)
}

/// As [`map`], with at least `min_len` items per task.
fn map_grained<T: Send>(n: usize, min_len: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        (0..n)
            .into_par_iter()
            .with_min_len(min_len)
            .map(f)
            .collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = min_len;
        (0..n).map(f).collect()
    }
}

/// [`map`] into `out` (cleared first), reusing its allocation: a caller
/// that maps batch after batch can keep two buffers rather than allocate
/// fresh pages, which the kernel then faults in, for every batch.
pub(crate) fn map_into<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send, out: &mut Vec<T>) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        (0..n)
            .into_par_iter()
            .with_min_len(MIN_TASK)
            .map(f)
            .collect_into_vec(out);
    }
    #[cfg(target_arch = "wasm32")]
    {
        out.clear();
        out.extend((0..n).map(f));
    }
}

/// `out[i] = f(i)` for every `i`, in parallel, into an existing buffer (no
/// allocation; each entry is written by exactly one task, so the result does
/// not depend on the number of threads).
pub(crate) fn fill<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        out.par_iter_mut()
            .with_min_len(MIN_TASK)
            .enumerate()
            .for_each(|(i, o)| *o = f(i));
    }
    #[cfg(target_arch = "wasm32")]
    {
        for (i, o) in out.iter_mut().enumerate() {
            *o = f(i);
        }
    }
}

/// `(a(), b())`, run in parallel on native targets (sequentially on
/// wasm32); each result is what it would be alone.
pub(crate) fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rayon::join(a, b)
    }
    #[cfg(target_arch = "wasm32")]
    {
        (a(), b())
    }
}

/// `Σ f(i)`, summed in fixed chunks of [`SUM_CHUNK`] and then over chunks in
/// order: deterministic regardless of scheduling.
pub(crate) fn sum(n: usize, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    let chunks = n.div_ceil(SUM_CHUNK);
    map_grained(chunks, 1, |c| {
        let end = ((c + 1) * SUM_CHUNK).min(n);
        (c * SUM_CHUNK..end).map(&f).sum::<f64>()
    })
    .into_iter()
    .sum()
}
