//! Independent work items computed in parallel on native targets (one after
//! the other on wasm32, where rayon is not available).

/// `[f(item), …]` in item order, or the first error in item order; the
/// items are computed in parallel on native targets, each as it would be
/// alone (the result does not depend on the number of threads).
pub(crate) fn try_map<T: Send, U: Send, E: Send>(
    items: Vec<T>,
    f: impl Fn(T) -> Result<U, E> + Sync + Send,
) -> Result<Vec<U>, E> {
    #[cfg(not(target_arch = "wasm32"))]
    let results: Vec<_> = {
        use rayon::prelude::*;
        items.into_par_iter().map(f).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let results: Vec<_> = items.into_iter().map(f).collect();
    results.into_iter().collect()
}

/// `(a(), b())`, in parallel on native targets (one after the other on
/// wasm32).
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

/// The number of threads [`try_map`] and [`join`] share (1 on wasm32).
pub(crate) fn threads() -> usize {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rayon::current_num_threads()
    }
    #[cfg(target_arch = "wasm32")]
    {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::try_map;

    #[test]
    fn results_keep_item_order_and_the_first_error_wins() {
        let squares: Result<Vec<u64>, usize> = try_map((0..100u64).collect(), |i| Ok(i * i));
        assert_eq!(
            squares.unwrap(),
            (0..100u64).map(|i| i * i).collect::<Vec<_>>()
        );
        let failed: Result<Vec<u64>, u64> = try_map((0..100u64).collect(), |i| {
            if i % 30 == 29 { Err(i) } else { Ok(i) }
        });
        assert_eq!(failed, Err(29));
    }
}
