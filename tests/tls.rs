//! Issue 10: TLS on the real server (ALPN h2 for gRPC and http/1.1 for JSON on one port), client
//! certificates required or optional, plain text refused, and the plain operations port.
//! Loopback only; certificates are made for each test by rcgen.

mod common;

use common::server::spawn;
use common::tls::{
    Pki, RemoveOnDrop, client, grpc_channel, http1, pki, status, write_server_files,
};
use slopesteer::pb::slopesteer_client::SlopesteerClient;

const SOLVE: &str = include_str!("../examples/solve_request.json");

async fn solve_over_http(
    addr: std::net::SocketAddr,
    tls: &tokio_rustls::TlsConnector,
) -> Option<u16> {
    http1(
        addr,
        tls,
        "POST",
        "/v1/solve",
        &[("content-type", "application/json")],
        SOLVE,
    )
    .await
    .ok()
    .and_then(|r| status(&r))
}

async fn solve_over_grpc(addr: std::net::SocketAddr, tls: tokio_rustls::TlsConnector) -> bool {
    let Ok(ch) = grpc_channel(addr, tls).await else {
        return false;
    };
    let req =
        slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", 10.0, 60.0, 20.0);
    SlopesteerClient::new(ch)
        .solve(req)
        .await
        .is_ok_and(|r| r.into_inner().feasible)
}

fn files(
    name: &str,
    p: &Pki,
) -> (
    std::path::PathBuf,
    std::path::PathBuf,
    std::path::PathBuf,
    RemoveOnDrop,
) {
    let (c, k, ca) = write_server_files(name, p);
    let dir = RemoveOnDrop(c.parent().expect("a directory").to_path_buf());
    (c, k, ca, dir)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tls_serves_json_and_grpc_and_refuses_plain_text() {
    let p = pki("test CA");
    let (cert, key, _, _dir) = files("slopesteer-tls-plain", &p);
    let s = spawn(|c| {
        c.tls_cert = Some(cert.clone());
        c.tls_key = Some(key.clone());
    })
    .await;
    let h1 = client(&p.ca, None, b"http/1.1");
    assert_eq!(solve_over_http(s.addr, &h1).await, Some(200));
    assert!(solve_over_grpc(s.addr, client(&p.ca, None, b"h2")).await);
    // A client that does not trust our CA refuses the server.
    let other = pki("another CA");
    assert_eq!(
        solve_over_http(s.addr, &client(&other.ca, None, b"http/1.1")).await,
        None
    );
    // Plain HTTP on the TLS port gets no HTTP answer.
    let plain = reqwest::Client::new()
        .post(format!("http://{}/v1/solve", s.addr))
        .header("content-type", "application/json")
        .body(SOLVE)
        .send()
        .await;
    assert!(plain.is_err(), "plain text on a TLS port: {plain:?}");
    // Over TLS every answer asks browsers to stay on HTTPS (RFC 6797), and says nosniff.
    let health = http1(s.addr, &h1, "GET", "/healthz", &[], "")
        .await
        .unwrap()
        .to_ascii_lowercase();
    assert!(
        health.contains("strict-transport-security: max-age=31536000"),
        "{health}"
    );
    assert!(
        health.contains("x-content-type-options: nosniff"),
        "{health}"
    );
    let m = http1(s.addr, &h1, "GET", "/metrics", &[], "")
        .await
        .unwrap();
    assert!(
        m.lines().any(
            |l| l.starts_with("slopesteer_tls_handshake_failures_total ") && !l.ends_with(" 0")
        ),
        "{m}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn client_certificates_required_or_optional() {
    let p = pki("test CA");
    let rogue = pki("rogue CA");
    let (cert, key, ca, _dir) = files("slopesteer-tls-mutual", &p);
    for optional in [false, true] {
        let s = spawn(|c| {
            c.tls_cert = Some(cert.clone());
            c.tls_key = Some(key.clone());
            c.tls_client_ca = Some(ca.clone());
            c.tls_client_optional = optional;
        })
        .await;
        let with = |alpn: &[u8]| client(&p.ca, Some((&p.client_cert, &p.client_key)), alpn);
        assert_eq!(
            solve_over_http(s.addr, &with(b"http/1.1")).await,
            Some(200),
            "optional {optional}"
        );
        assert!(solve_over_grpc(s.addr, with(b"h2")).await);
        // A certificate from another CA is refused, required or not.
        let forged = client(
            &p.ca,
            Some((&rogue.client_cert, &rogue.client_key)),
            b"http/1.1",
        );
        assert_eq!(solve_over_http(s.addr, &forged).await, None);
        assert!(
            !solve_over_grpc(
                s.addr,
                client(&p.ca, Some((&rogue.client_cert, &rogue.client_key)), b"h2")
            )
            .await
        );
        // No certificate: refused when required, let in when optional.
        let none = client(&p.ca, None, b"http/1.1");
        let want = if optional { Some(200) } else { None };
        assert_eq!(
            solve_over_http(s.addr, &none).await,
            want,
            "optional {optional}"
        );
        s.shutdown();
        s.stopped().await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ops_port_is_plain_and_open_while_the_api_wants_tls_and_a_key() {
    let p = pki("test CA");
    let (cert, key, _, _dir) = files("slopesteer-tls-ops", &p);
    let s = spawn(|c| {
        c.tls_cert = Some(cert.clone());
        c.tls_key = Some(key.clone());
        c.api_keys = Some("k1".into());
        c.ops_listen = Some("127.0.0.1:0".parse().unwrap());
    })
    .await;
    let ops = s.ops_addr.expect("ops port bound");
    for path in ["/healthz", "/readyz", "/metrics"] {
        let r = reqwest::get(format!("http://{ops}{path}")).await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
    }
    // Only those: the API is not on the ops port.
    let r = reqwest::Client::new()
        .post(format!("http://{ops}/v1/solve"))
        .header("content-type", "application/json")
        .body(SOLVE)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
    // gRPC health over h2c on the ops port (the kubelet's gRPC probe speaks no TLS).
    let ch = tonic::transport::Channel::from_shared(format!("http://{ops}"))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let h = tonic_health::pb::health_client::HealthClient::new(ch)
        .check(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        })
        .await
        .unwrap();
    assert_eq!(h.into_inner().status, 1);
    // The main port: TLS, and a key.
    let h1 = client(&p.ca, None, b"http/1.1");
    assert_eq!(solve_over_http(s.addr, &h1).await, Some(401));
    let r = http1(
        s.addr,
        &h1,
        "POST",
        "/v1/solve",
        &[("content-type", "application/json"), ("x-api-key", "k1")],
        SOLVE,
    )
    .await
    .unwrap();
    assert_eq!(status(&r), Some(200), "{r}");
}

#[tokio::test]
async fn a_missing_or_bad_tls_file_stops_the_start() {
    let p = pki("test CA");
    let (cert, key, _, _dir) = files("slopesteer-tls-bad", &p);
    let bad = std::env::temp_dir().join(format!("slopesteer-tls-notpem-{}", std::process::id()));
    std::fs::write(&bad, "not a certificate").unwrap();
    let _bad = RemoveOnDrop(bad.clone());
    for (c, k) in [
        (bad.clone(), key.clone()),
        (cert.clone(), bad.clone()),
        (cert.with_extension("missing"), key.clone()),
    ] {
        let mut config = slopesteer::config::ServeConfig::default_for_tests();
        config.tls_cert = Some(c.clone());
        config.tls_key = Some(k.clone());
        let e = slopesteer::api::server::start(config)
            .await
            .expect_err("bad TLS files refuse to start");
        assert!(
            e.to_string().contains("TLS"),
            "the error names TLS and the file: {e}"
        );
    }
}
