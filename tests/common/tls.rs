//! Test PKI (rcgen) and TLS clients (rustls): raw HTTP/1.1 over TLS and a tonic channel over a
//! TLS connector with ALPN h2.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use rustls::ClientConfig;
use rustls_pki_types::pem::PemObject;
use rustls_pki_types::{CertificateDer, PrivateKeyDer, ServerName};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio_rustls::TlsConnector;
use tokio_rustls::client::TlsStream;

/// A CA with one server and one client certificate, as PEM.
pub struct Pki {
    /// The CA certificate.
    pub ca: String,
    /// Server certificate for `localhost` and `127.0.0.1`.
    pub server_cert: String,
    /// Server key.
    pub server_key: String,
    /// Client certificate (clientAuth).
    pub client_cert: String,
    /// Client key.
    pub client_key: String,
}

fn leaf(
    name: &str,
    sans: &[&str],
    usage: ExtendedKeyUsagePurpose,
    ca: &Issuer<'_, KeyPair>,
) -> (String, String) {
    let mut p = CertificateParams::new(sans.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        .expect("names are valid");
    p.distinguished_name.push(DnType::CommonName, name);
    p.extended_key_usages.push(usage);
    p.key_usages.push(KeyUsagePurpose::DigitalSignature);
    let key = KeyPair::generate().expect("key");
    let cert = p.signed_by(&key, ca).expect("signs");
    (cert.pem(), key.serialize_pem())
}

/// A fresh CA named `name` and its two leaves.
pub fn pki(name: &str) -> Pki {
    let mut p = CertificateParams::new(Vec::<String>::new()).expect("no names");
    p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    p.distinguished_name.push(DnType::CommonName, name);
    p.key_usages.push(KeyUsagePurpose::KeyCertSign);
    p.key_usages.push(KeyUsagePurpose::DigitalSignature);
    let key = KeyPair::generate().expect("key");
    let ca_cert = p.self_signed(&key).expect("self-signs");
    let issuer = Issuer::new(p, key);
    let (server_cert, server_key) = leaf(
        "slopesteer",
        &["localhost", "127.0.0.1"],
        ExtendedKeyUsagePurpose::ServerAuth,
        &issuer,
    );
    let (client_cert, client_key) = leaf(
        "planner",
        &["planner.example.org"],
        ExtendedKeyUsagePurpose::ClientAuth,
        &issuer,
    );
    Pki {
        ca: ca_cert.pem(),
        server_cert,
        server_key,
        client_cert,
        client_key,
    }
}

/// Server files written under a fresh directory: (cert, key, ca).
pub fn write_server_files(dir_name: &str, pki: &Pki) -> (PathBuf, PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("{dir_name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let files = (dir.join("tls.crt"), dir.join("tls.key"), dir.join("ca.crt"));
    write(&files.0, &pki.server_cert);
    write(&files.1, &pki.server_key);
    write(&files.2, &pki.ca);
    files
}

/// Removes a directory when dropped (test files).
pub struct RemoveOnDrop(pub PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0).or_else(|_| std::fs::remove_file(&self.0));
    }
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).expect("writes");
}

/// A client that trusts `ca`, offers `identity` (cert, key PEM) if given, and asks for `alpn`.
pub fn client(ca: &str, identity: Option<(&str, &str)>, alpn: &[u8]) -> TlsConnector {
    let mut roots = rustls::RootCertStore::empty();
    for c in CertificateDer::pem_slice_iter(ca.as_bytes()) {
        roots.add(c.expect("CA PEM")).expect("CA adds");
    }
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let b = ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .expect("versions")
        .with_root_certificates(roots);
    let mut config = match identity {
        None => b.with_no_client_auth(),
        Some((cert, key)) => b
            .with_client_auth_cert(
                CertificateDer::pem_slice_iter(cert.as_bytes())
                    .collect::<Result<Vec<_>, _>>()
                    .expect("cert PEM"),
                PrivateKeyDer::from_pem_slice(key.as_bytes()).expect("key PEM"),
            )
            .expect("identity"),
    };
    config.alpn_protocols = vec![alpn.to_vec()];
    TlsConnector::from(Arc::new(config))
}

/// Connects and completes the handshake (for TLS 1.3 a refused client certificate shows only
/// on the first read, so callers must also send a request).
pub async fn connect(
    addr: std::net::SocketAddr,
    tls: &TlsConnector,
) -> std::io::Result<TlsStream<TcpStream>> {
    let tcp = TcpStream::connect(addr).await?;
    tls.connect(ServerName::try_from("localhost").expect("name"), tcp)
        .await
}

/// One HTTP/1.1 request over TLS (`Connection: close`); the whole response text, or the error.
pub async fn http1(
    addr: std::net::SocketAddr,
    tls: &TlsConnector,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> std::io::Result<String> {
    let mut s = connect(addr, tls).await?;
    let mut req = format!(
        "{method} {path} HTTP/1.1\r\nhost: localhost\r\nconnection: close\r\ncontent-length: {}\r\n",
        body.len()
    );
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    req.push_str("\r\n");
    req.push_str(body);
    s.write_all(req.as_bytes()).await?;
    let mut out = Vec::new();
    tokio::time::timeout(std::time::Duration::from_secs(10), s.read_to_end(&mut out))
        .await
        .map_err(|_| std::io::Error::other("no answer within 10 s"))??;
    Ok(String::from_utf8_lossy(&out).into_owned())
}

/// The status code of an HTTP/1.1 response text.
pub fn status(response: &str) -> Option<u16> {
    response.split(' ').nth(1)?.parse().ok()
}

/// A tonic channel over TLS (ALPN h2) to `addr`.
pub async fn grpc_channel(
    addr: std::net::SocketAddr,
    tls: TlsConnector,
) -> Result<tonic::transport::Channel, tonic::transport::Error> {
    tonic::transport::Endpoint::from_shared(format!("http://{addr}"))
        .expect("uri")
        .connect_with_connector(tower::service_fn(move |_uri| {
            let tls = tls.clone();
            async move { connect(addr, &tls).await.map(hyper_util::rt::TokioIo::new) }
        }))
        .await
}
