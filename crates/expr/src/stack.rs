//! Stack growth for the recursive passes over the syntax tree.
//!
//! The tree's depth is bounded (see `ast::MAX_TREE_DEPTH`), but an unoptimised build spends a
//! couple of KiB of stack per level, so a tree at the bound could exhaust a small thread stack.
//! Each recursive pass therefore checks, once per level, that a red zone is left and continues
//! on a fresh heap-allocated stack segment otherwise. The check is a thread-local read and a
//! comparison; the compiled time functions do not use it (their trees are small and their frames
//! tiny, and they run in the ODE right-hand side).

/// Stack that must remain before descending one more level.
const RED_ZONE: usize = 64 * 1024;
/// Size of each new stack segment.
const SEGMENT: usize = 1024 * 1024;

#[inline]
pub(crate) fn guard<R>(f: impl FnOnce() -> R) -> R {
    stacker::maybe_grow(RED_ZONE, SEGMENT, f)
}
