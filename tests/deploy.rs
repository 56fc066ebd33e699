//! No container engine runs here, so the manifests are checked as data: they parse, and their
//! probe paths and ports are served by the real server started with the manifest's settings
//! (API keys from the Secret's shape, TLS from certificates made here, the ops port).

mod common;

use common::tls::{client, http1, pki, status};
use serde_yaml_ng::Value;
use slopesteer::config::ServeConfig;

fn yaml(path: &str) -> Value {
    let text =
        std::fs::read_to_string(format!("{}/deploy/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    serde_yaml_ng::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn port_named(c: &Value, name: &str) -> u64 {
    c["ports"]
        .as_sequence()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("port {name}"))["containerPort"]
        .as_u64()
        .unwrap()
}

fn mount_for<'a>(c: &'a Value, file: &str) -> &'a Value {
    c["volumeMounts"]
        .as_sequence()
        .unwrap()
        .iter()
        .find(|m| file.starts_with(m["mountPath"].as_str().unwrap()))
        .unwrap_or_else(|| panic!("no mount holds {file}"))
}

fn volume_secret<'a>(d: &'a Value, volume: &Value) -> &'a Value {
    &d["spec"]["template"]["spec"]["volumes"]
        .as_sequence()
        .unwrap()
        .iter()
        .find(|v| v["name"] == *volume)
        .unwrap_or_else(|| panic!("volume {volume:?}"))["secret"]["secretName"]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn manifests_match_the_server() {
    let d = yaml("k8s/deployment.yaml");
    let c = &d["spec"]["template"]["spec"]["containers"][0];
    let env = |name: &str| {
        c["env"]
            .as_sequence()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name)
            .and_then(|e| e["value"].as_str())
            .map(str::to_string)
    };
    let port = port_named(c, "https");
    let ops_port = port_named(c, "ops");
    let listen = env("SLOPESTEER_LISTEN").unwrap();
    assert!(
        listen.ends_with(&format!(":{port}")),
        "listen {listen} vs port {port}"
    );
    let ops_listen = env("SLOPESTEER_OPS_LISTEN").expect("ops port set");
    assert!(ops_listen.ends_with(&format!(":{ops_port}")));
    // Probes go to the plain ops port; the Service exposes only the API port.
    assert_eq!(
        c["readinessProbe"]["httpGet"]["port"].as_u64(),
        Some(ops_port)
    );
    assert_eq!(
        c["livenessProbe"]["httpGet"]["port"].as_u64(),
        Some(ops_port)
    );
    assert_eq!(c["startupProbe"]["grpc"]["port"].as_u64(), Some(ops_port));
    let ann = &d["spec"]["template"]["metadata"]["annotations"];
    assert_eq!(
        ann["prometheus.io/port"].as_str(),
        Some(&*ops_port.to_string())
    );
    // Shutdown budget: preStop sleep + readiness grace + drain fit the termination grace
    // period, and the readiness probe notices the 503 within the grace period.
    let grace = d["spec"]["template"]["spec"]["terminationGracePeriodSeconds"]
        .as_u64()
        .unwrap();
    let ms = |name: &str| -> u64 {
        env(name)
            .unwrap_or_else(|| panic!("{name} set"))
            .parse()
            .unwrap()
    };
    let (drain_grace, drain) = (
        ms("SLOPESTEER_DRAIN_GRACE_MS"),
        ms("SLOPESTEER_DRAIN_TIMEOUT_MS"),
    );
    let pre_stop = c["lifecycle"]["preStop"]["sleep"]["seconds"]
        .as_u64()
        .expect("a preStop sleep");
    assert!(
        grace * 1000 > pre_stop * 1000 + drain_grace + drain,
        "terminationGracePeriodSeconds {grace} s covers preStop {pre_stop} s + grace {drain_grace} ms + drain {drain} ms"
    );
    let ready = &c["readinessProbe"];
    let notices =
        ready["periodSeconds"].as_u64().unwrap() * ready["failureThreshold"].as_u64().unwrap();
    assert!(
        notices * 1000 <= drain_grace,
        "readiness fails within the grace period"
    );
    assert!(drain_grace > 0 && ServeConfig::default_for_tests().drain_grace_ms == 0);

    // Hardened pod and container.
    let pod = &d["spec"]["template"]["spec"];
    let psc = &pod["securityContext"];
    assert_eq!(psc["runAsNonRoot"].as_bool(), Some(true));
    assert!(psc["runAsUser"].as_u64().unwrap() > 0);
    assert_eq!(psc["seccompProfile"]["type"], "RuntimeDefault");
    let csc = &c["securityContext"];
    assert_eq!(csc["allowPrivilegeEscalation"].as_bool(), Some(false));
    assert_eq!(csc["readOnlyRootFilesystem"].as_bool(), Some(true));
    assert_eq!(csc["capabilities"]["drop"][0], "ALL");
    let spread = pod["topologySpreadConstraints"]
        .as_sequence()
        .expect("topology spread");
    let keys: Vec<&str> = spread
        .iter()
        .map(|t| t["topologyKey"].as_str().unwrap())
        .collect();
    assert!(
        keys.contains(&"kubernetes.io/hostname") && keys.contains(&"topology.kubernetes.io/zone")
    );
    for t in spread {
        assert_eq!(
            t["labelSelector"]["matchLabels"],
            d["spec"]["selector"]["matchLabels"]
        );
    }
    // A fully qualified, pinned image: registry host, repository, a tag that is not latest.
    let image = c["image"].as_str().unwrap();
    let (repo, tag) = image.rsplit_once(':').expect("a tag");
    assert!(
        repo.split('/').next().unwrap().contains('.'),
        "registry host in {image}"
    );
    assert!(tag != "latest" && !tag.is_empty(), "{image}");
    // The gRPC Service is headless (clients balance over the pods), on the API port.
    let g = yaml("k8s/service-grpc.yaml");
    assert_eq!(g["spec"]["clusterIP"], "None");
    assert_eq!(g["spec"]["selector"], d["spec"]["selector"]["matchLabels"]);
    assert_eq!(
        g["spec"]["ports"][0]["targetPort"].as_u64(),
        Some(port_named(c, "https"))
    );
    let svc = yaml("k8s/service.yaml");
    let svc_ports = svc["spec"]["ports"].as_sequence().unwrap();
    assert_eq!(svc_ports.len(), 1, "the ops port is not exposed");
    assert_eq!(svc_ports[0]["targetPort"].as_u64(), Some(port));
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
    assert!(hc_url.starts_with(&format!("http://127.0.0.1:{ops_port}/")));
    let dockerfile =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/Dockerfile")).unwrap();
    assert!(dockerfile.contains("USER 10001") && dockerfile.contains("HEALTHCHECK"));
    // Base images by fully qualified names (podman refuses short names); a stripped binary.
    for line in dockerfile.lines().filter(|l| l.starts_with("FROM ")) {
        let image = line.split_whitespace().nth(1).unwrap();
        assert!(image.starts_with("docker.io/library/"), "{line}");
    }
    assert!(dockerfile.contains("CARGO_PROFILE_RELEASE_STRIP=symbols"));
    assert!(dockerfile.contains(&format!("EXPOSE {port} {ops_port}")));
    assert!(dockerfile.contains(&format!("curl -fsS http://127.0.0.1:{ops_port}/healthz")));

    // TLS from the cert-manager Certificate's Secret, mounted where the env says.
    let cert_file = env("SLOPESTEER_TLS_CERT").expect("TLS cert set");
    let key_file = env("SLOPESTEER_TLS_KEY").expect("TLS key set");
    let tls_mount = mount_for(c, &cert_file);
    assert!(key_file.starts_with(tls_mount["mountPath"].as_str().unwrap()));
    let certificate = yaml("k8s/certificate.yaml");
    assert_eq!(certificate["kind"], "Certificate");
    assert_eq!(
        certificate["spec"]["secretName"],
        *volume_secret(&d, &tls_mount["name"])
    );
    // cert-manager writes tls.crt and tls.key.
    assert!(cert_file.ends_with("/tls.crt") && key_file.ends_with("/tls.key"));

    // API keys from their Secret.
    let keys_file = env("SLOPESTEER_API_KEYS_FILE").expect("keys file set");
    let keys_mount = mount_for(c, &keys_file);
    let secret = yaml("k8s/secret.example.yaml");
    assert_eq!(
        secret["metadata"]["name"],
        *volume_secret(&d, &keys_mount["name"])
    );
    let key_name = keys_file.rsplit('/').next().unwrap();
    let keys_text = secret["stringData"][key_name]
        .as_str()
        .expect("the file's key")
        .to_string();
    let dir = std::env::temp_dir().join(format!("slopesteer-deploy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let local = |f: &str| dir.join(f.rsplit('/').next().unwrap());
    let p = pki("cluster CA");
    std::fs::write(local(&keys_file), &keys_text).unwrap();
    std::fs::write(local(&cert_file), &p.server_cert).unwrap();
    std::fs::write(local(&key_file), &p.server_key).unwrap();
    let mut config = ServeConfig::default_for_tests();
    config.api_keys_file = Some(local(&keys_file));
    config.tls_cert = Some(local(&cert_file));
    config.tls_key = Some(local(&key_file));
    config.ops_listen = Some("127.0.0.1:0".parse().unwrap());
    config.public_metrics = env("SLOPESTEER_PUBLIC_METRICS").as_deref() == Some("true");
    config.cors_origins = env("SLOPESTEER_CORS_ORIGINS").expect("origins set");
    let s = slopesteer::api::server::start(config).await.unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let ops = s.ops_addr.expect("ops port");
    let tls = client(&p.ca, None, b"http/1.1");
    let solve = include_str!("../examples/solve_request.json");
    let ct = ("content-type", "application/json");
    let r = http1(s.addr, &tls, "POST", "/v1/solve", &[ct], solve)
        .await
        .unwrap();
    assert_eq!(status(&r), Some(401), "{r}");
    let key = keys_text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .unwrap()
        .trim();
    let bearer = format!("Bearer {key}");
    let r = http1(
        s.addr,
        &tls,
        "POST",
        "/v1/solve",
        &[ct, ("authorization", &bearer)],
        solve,
    )
    .await
    .unwrap();
    assert_eq!(status(&r), Some(200), "{r}");
    // The probed paths and Prometheus's scrape answer 200 on the plain ops port without a key
    // (as kubelet and Prometheus call them); gRPC health answers SERVING there.
    for path in [
        c["readinessProbe"]["httpGet"]["path"]
            .as_str()
            .unwrap()
            .to_string(),
        c["livenessProbe"]["httpGet"]["path"]
            .as_str()
            .unwrap()
            .to_string(),
        ann["prometheus.io/path"].as_str().unwrap().to_string(),
        hc_url
            .trim_start_matches(&format!("http://127.0.0.1:{ops_port}"))
            .to_string(),
    ] {
        let r = reqwest::get(format!("http://{ops}{path}")).await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
    }
    let ch = tonic::transport::Channel::from_shared(format!("http://{ops}"))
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
