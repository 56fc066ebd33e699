//! Cooperative cancellation of long computations. The service sets the flag when a
//! request's deadline passes, its client goes away or the server stops draining; every solve
//! checks it on entry and between continuation stages, so sweeps, batches, envelopes, cost grids
//! and uncertain-soil runs stop within one Newton solve. Plain atomics: no runtime in the core.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A cancellation flag, optionally tied to a parent (the server's own) that cancels it too.
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    own: Arc<AtomicBool>,
    parent: Option<Arc<AtomicBool>>,
}

impl Cancel {
    /// A fresh flag, not cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// A fresh flag that is also cancelled when `parent` is.
    pub fn child_of(parent: &Cancel) -> Self {
        Cancel {
            own: Arc::new(AtomicBool::new(false)),
            parent: Some(parent.own.clone()),
        }
    }

    /// Cancels this flag (and every child of it).
    pub fn cancel(&self) {
        self.own.store(true, Ordering::Relaxed);
    }

    /// True once this flag or its parent was cancelled.
    pub fn is_cancelled(&self) -> bool {
        self.own.load(Ordering::Relaxed)
            || self
                .parent
                .as_ref()
                .is_some_and(|p| p.load(Ordering::Relaxed))
    }
}

/// Two handles are equal when they share the same flags.
impl PartialEq for Cancel {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.own, &other.own)
            && match (&self.parent, &other.parent) {
                (Some(a), Some(b)) => Arc::ptr_eq(a, b),
                (None, None) => true,
                _ => false,
            }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parent_cancels_its_children_and_not_the_reverse() {
        let server = Cancel::new();
        let request = Cancel::child_of(&server);
        let other = Cancel::child_of(&server);
        assert!(!request.is_cancelled());
        request.cancel();
        assert!(request.is_cancelled() && !other.is_cancelled() && !server.is_cancelled());
        server.cancel();
        assert!(other.is_cancelled());
    }
}
