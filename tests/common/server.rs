//! The real server on an ephemeral loopback port, and clients for it.

use serde_json::Value;
use slopesteer::api::config::ServeConfig;
use slopesteer::api::server::{Running, start};
use slopesteer::pb::slopesteer_client::SlopesteerClient;
use tonic::transport::Channel;

/// Starts a server with the test defaults changed by `f`.
pub async fn spawn(f: impl FnOnce(&mut ServeConfig)) -> Running {
    let mut c = ServeConfig::default_for_tests();
    f(&mut c);
    start(c).await.expect("server starts")
}

/// `http://addr/path`.
pub fn url(s: &Running, path: &str) -> String {
    format!("http://{}{}", s.addr, path)
}

/// A gRPC client on the main port.
pub async fn grpc(s: &Running) -> SlopesteerClient<Channel> {
    SlopesteerClient::connect(format!("http://{}", s.addr))
        .await
        .expect("gRPC connects")
}

/// POSTs JSON.
pub async fn post(s: &Running, path: &str, body: &Value) -> reqwest::Response {
    reqwest::Client::new()
        .post(url(s, path))
        .json(body)
        .send()
        .await
        .expect("HTTP answers")
}
