//! Load-test ceiling, only with `serve --loadtest-ceiling`: endpoints that go through
//! the same HTTP and gRPC stacks (routing, middleware, body read or protobuf decode, encode) but
//! neither validate nor solve, and answer a fixed body of the size of a real answer (the
//! reference RV-5 solve). A load test reports its figures as a ratio to these.

use std::sync::Arc;

use axum::Router;
use axum::body::Bytes;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::post;
use tonic::{Request, Response, Status};

use crate::model::{presets, solve};
use crate::pb;
use crate::wire::response::SolveResponse;

/// The reference answer served by the ceiling (the RV-5 solve, model §8.2).
pub fn reference_answer() -> SolveResponse {
    let p = presets::reference_problem(10.0, 60.0, 20.0);
    let sol = solve(&p).expect("the reference problem is valid");
    SolveResponse::from(&sol)
}

/// `POST /v1/ceiling`: reads the body, answers the fixed JSON.
pub fn http_routes() -> Router {
    let body = Bytes::from(serde_json::to_vec(&reference_answer()).unwrap_or_default());
    Router::new().route(
        "/v1/ceiling",
        post(move |_req: Bytes| {
            let body = body.clone();
            async move { ([(header::CONTENT_TYPE, "application/json")], body).into_response() }
        }),
    )
}

/// The gRPC ceiling service.
#[derive(Debug, Clone)]
pub struct CeilingGrpc {
    answer: Arc<pb::SolveResponse>,
}

impl Default for CeilingGrpc {
    fn default() -> Self {
        CeilingGrpc {
            answer: Arc::new(super::grpc::response_pb(&reference_answer())),
        }
    }
}

#[tonic::async_trait]
impl pb::ceiling_server::Ceiling for CeilingGrpc {
    async fn solve(
        &self,
        _req: Request<pb::SolveRequest>,
    ) -> Result<Response<pb::SolveResponse>, Status> {
        Ok(Response::new((*self.answer).clone()))
    }
}
