//! No container engine runs here, so the manifests are checked as data: they parse, and their
//! probe paths and ports are served by the real server.

use serde_yaml_ng::Value;
use slopesteer::api::config::ServeConfig;

fn yaml(path: &str) -> Value {
    let text =
        std::fs::read_to_string(format!("{}/deploy/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    serde_yaml_ng::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn manifests_match_the_server() {
    let d = yaml("k8s/deployment.yaml");
    let c = &d["spec"]["template"]["spec"]["containers"][0];
    let port = c["ports"][0]["containerPort"].as_u64().unwrap();
    let listen = c["env"]
        .as_sequence()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "SLOPESTEER_LISTEN")
        .unwrap()["value"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        listen.ends_with(&format!(":{port}")),
        "listen {listen} vs port {port}"
    );
    assert_eq!(c["readinessProbe"]["httpGet"]["port"].as_u64(), Some(port));
    assert_eq!(c["livenessProbe"]["httpGet"]["port"].as_u64(), Some(port));
    assert_eq!(c["startupProbe"]["grpc"]["port"].as_u64(), Some(port));
    let grace = d["spec"]["template"]["spec"]["terminationGracePeriodSeconds"]
        .as_u64()
        .unwrap();
    assert!(grace * 1000 > ServeConfig::default_for_tests().drain_timeout_ms);
    let svc = yaml("k8s/service.yaml");
    assert_eq!(svc["spec"]["ports"][0]["targetPort"].as_u64(), Some(port));
    assert_eq!(
        svc["spec"]["selector"],
        d["spec"]["selector"]["matchLabels"]
    );
    let hpa = yaml("k8s/hpa.yaml");
    assert_eq!(hpa["spec"]["scaleTargetRef"]["name"], d["metadata"]["name"]);
    assert_eq!(hpa["spec"]["metrics"][0]["resource"]["name"], "cpu");
    let pdb = yaml("k8s/pdb.yaml");
    assert_eq!(
        pdb["spec"]["selector"]["matchLabels"],
        d["spec"]["selector"]["matchLabels"]
    );
    let compose = yaml("docker-compose.yml");
    let hc = compose["services"]["slopesteer"]["healthcheck"]["test"]
        .as_sequence()
        .unwrap();
    let hc_url = hc.last().unwrap().as_str().unwrap().to_string();
    let dockerfile =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/Dockerfile")).unwrap();
    assert!(dockerfile.contains("USER 10001") && dockerfile.contains("HEALTHCHECK"));
    assert!(dockerfile.contains(&format!("EXPOSE {port}")));

    // The deployment requires API keys from its Secret, with public metrics.
    let env = |name: &str| {
        c["env"]
            .as_sequence()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name)
            .and_then(|e| e["value"].as_str())
            .map(str::to_string)
    };
    let keys_file = env("SLOPESTEER_API_KEYS_FILE").expect("keys file set");
    let mount = &c["volumeMounts"][0];
    assert!(keys_file.starts_with(mount["mountPath"].as_str().unwrap()));
    let secret = yaml("k8s/secret.example.yaml");
    assert_eq!(
        secret["metadata"]["name"],
        d["spec"]["template"]["spec"]["volumes"][0]["secret"]["secretName"]
    );
    let key_name = keys_file.rsplit('/').next().unwrap();
    let keys_text = secret["stringData"][key_name]
        .as_str()
        .expect("the file's key")
        .to_string();
    let local_keys =
        std::env::temp_dir().join(format!("slopesteer-deploy-keys-{}", std::process::id()));
    std::fs::write(&local_keys, &keys_text).unwrap();
    let mut config = ServeConfig::default_for_tests();
    config.api_keys_file = Some(local_keys.clone());
    config.public_metrics = env("SLOPESTEER_PUBLIC_METRICS").as_deref() == Some("true");
    config.cors_origins = env("SLOPESTEER_CORS_ORIGINS").expect("origins set");
    // The probed paths exist on the real server and answer 200 without a key (as kubelet
    // probes); gRPC health answers SERVING; the API itself wants the key.
    let s = slopesteer::api::server::start(config).await.unwrap();
    std::fs::remove_file(&local_keys).unwrap();
    let r = reqwest::Client::new()
        .post(format!("http://{}/v1/solve", s.addr))
        .header("content-type", "application/json")
        .body(include_str!("../examples/solve_request.json"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 401);
    let key = keys_text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .unwrap()
        .trim();
    let r = reqwest::Client::new()
        .post(format!("http://{}/v1/solve", s.addr))
        .header("content-type", "application/json")
        .header("authorization", format!("Bearer {key}"))
        .body(include_str!("../examples/solve_request.json"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let m = reqwest::get(format!("http://{}/metrics", s.addr))
        .await
        .unwrap();
    assert_eq!(m.status(), 200, "Prometheus scrapes without a key");
    for path in [
        c["readinessProbe"]["httpGet"]["path"]
            .as_str()
            .unwrap()
            .to_string(),
        c["livenessProbe"]["httpGet"]["path"]
            .as_str()
            .unwrap()
            .to_string(),
        hc_url
            .trim_start_matches("http://127.0.0.1:8080")
            .to_string(),
    ] {
        let r = reqwest::get(format!("http://{}{}", s.addr, path))
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{path}");
    }
    let ch = tonic::transport::Channel::from_shared(format!("http://{}", s.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut h = tonic_health::pb::health_client::HealthClient::new(ch);
    let r = h
        .check(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        })
        .await
        .unwrap();
    assert_eq!(r.into_inner().status, 1);
}
