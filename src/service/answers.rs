//! Each transport's cache of encoded answers by the exact request (HTTP body bytes, protobuf
//! encoding): parsing is deterministic, so equal bytes mean an equal answer, and a repeated
//! identical request skips parsing, validation and encoding (the hot path of a planner). It
//! sits in front of the service's cache of solved equilibria, which both transports share.

use std::time::Duration;

use moka::future::Cache;

use super::{CacheStatus, Service, with_deadline};
use crate::metrics;
use crate::model::{Problem, Solution};
use crate::wire::ServiceError;

/// Encoded answers `V` by request bytes `K`, bounded by weight in bytes.
#[derive(Debug)]
pub struct AnswerCache<K, V>
where
    K: std::hash::Hash + Eq + Send + Sync + 'static,
    V: Clone + Send + Sync + 'static,
{
    cache: Cache<K, V, crate::service::key::FastHash>,
}

impl<K, V> AnswerCache<K, V>
where
    K: std::hash::Hash + Eq + Send + Sync + 'static,
    V: Clone + Send + Sync + 'static,
{
    /// A cache of at most `bytes`, each entry weighing `weigh(key, value)` bytes.
    pub fn new(bytes: u64, weigh: fn(&K, &V) -> u32) -> Self {
        AnswerCache {
            cache: Cache::builder()
                .max_capacity(bytes)
                .weigher(weigh)
                .build_with_hasher(crate::service::key::FastHash::default()),
        }
    }

    /// The encoded answer to the solve request `request`: the one given before to exactly
    /// these bytes, else `parse`, [`Service::solve`] within `deadline` and `encode`. An answer
    /// is kept by its bytes only once its problem has been solved before: one asked once (most
    /// of a planner's uncached traffic) would only cost an insert (in a profile the cache's
    /// bookkeeping was a tenth of such a request).
    pub async fn solve(
        &self,
        svc: &Service,
        request: K,
        deadline: Duration,
        parse: impl FnOnce(&K) -> Result<Problem, ServiceError>,
        encode: impl FnOnce(&Solution) -> Result<V, ServiceError>,
    ) -> Result<(V, CacheStatus), ServiceError> {
        if let Some(answer) = self.get(&request).await {
            return Ok((answer, CacheStatus::Hit));
        }
        svc.shed_early()?;
        let problem = parse(&request)?;
        let (solved, cache) = with_deadline(deadline, svc.solve(problem)).await?;
        let answer = encode(&solved.solution)?;
        if cache == CacheStatus::Hit {
            self.insert(request, answer.clone()).await;
        }
        Ok((answer, cache))
    }

    /// The answer to exactly this request, if one was given before (counted as a cache hit).
    async fn get<Q>(&self, request: &Q) -> Option<V>
    where
        K: std::borrow::Borrow<Q>,
        Q: std::hash::Hash + Eq + ?Sized,
    {
        let a = self.cache.get(request).await;
        if a.is_some() {
            metrics::cache(CacheStatus::Hit);
        }
        a
    }

    /// Remembers the answer to a request.
    async fn insert(&self, request: K, answer: V) {
        self.cache.insert(request, answer).await;
    }
}
