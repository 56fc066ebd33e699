//! TLS for the listeners: rustls on ring, ALPN `h2` and `http/1.1` (so gRPC and the
//! JSON API share one port as in plain text), optional client certificates (mutual TLS), and
//! certificate rotation without a restart (cert-manager renews the mounted Secret in place).
//!
//! Written here rather than taken from a crate: `axum-server` has its own accept loop that would
//! replace ours (connection cap, header time-out) and `tonic`'s TLS covers only gRPC; the PEM
//! parsing, verification and handshakes are rustls's.

use crate::config::ServeConfig;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};
use std::time::{Duration, SystemTime};

use rustls::ServerConfig;
use rustls::server::WebPkiClientVerifier;
use rustls_pki_types::pem::PemObject;
use rustls_pki_types::{CertificateDer, PrivateKeyDer};
use tokio_rustls::TlsAcceptor;

/// Where the PEM files are (flags in [`crate::config::ServeConfig`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// Certificate chain, leaf first.
    pub cert: PathBuf,
    /// Private key (PKCS#8, PKCS#1 or SEC1).
    pub key: PathBuf,
    /// CA bundle that client certificates must chain to; `None`: no client certificates.
    pub client_ca: Option<PathBuf>,
    /// With `client_ca`: also accept clients that present no certificate (those that present
    /// one must still present a valid one).
    pub client_optional: bool,
}

impl TlsFiles {
    /// The PEM files of the service's flags, when TLS is on.
    pub fn of(c: &ServeConfig) -> Option<TlsFiles> {
        Some(TlsFiles {
            cert: c.tls_cert.clone()?,
            key: c.tls_key.clone()?,
            client_ca: c.tls_client_ca.clone(),
            client_optional: c.tls_client_optional,
        })
    }
}

fn bad(path: &Path, what: impl std::fmt::Display) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("TLS {}: {what}", path.display()),
    )
}

fn certs(path: &Path) -> io::Result<Vec<CertificateDer<'static>>> {
    let certs = CertificateDer::pem_file_iter(path)
        .map_err(|e| bad(path, e))?
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(path, e))?;
    if certs.is_empty() {
        return Err(bad(path, "no CERTIFICATE block in the file"));
    }
    Ok(certs)
}

/// Reads the files and builds the rustls configuration.
pub fn load(files: &TlsFiles) -> io::Result<ServerConfig> {
    // ring: X25519 / P-256 key exchange, no post-quantum hybrid (rustls 0.23.48 deprecates the
    // ring provider for that). aws-lc-rs has it but is a long C build on these 2-core builders;
    // revisit when ring gains ML-KEM or the build can afford aws-lc.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let chain = certs(&files.cert)?;
    let key = PrivateKeyDer::from_pem_file(&files.key).map_err(|e| bad(&files.key, e))?;
    let builder = ServerConfig::builder_with_provider(provider.clone())
        .with_safe_default_protocol_versions()
        .map_err(|e| bad(&files.cert, e))?;
    let builder = match &files.client_ca {
        None => builder.with_no_client_auth(),
        Some(ca) => {
            let mut roots = rustls::RootCertStore::empty();
            for c in certs(ca)? {
                roots.add(c).map_err(|e| bad(ca, e))?;
            }
            let verifier =
                WebPkiClientVerifier::builder_with_provider(Arc::new(roots), provider.clone());
            let verifier = if files.client_optional {
                verifier.allow_unauthenticated()
            } else {
                verifier
            };
            builder.with_client_cert_verifier(verifier.build().map_err(|e| bad(ca, e))?)
        }
    };
    let mut config = builder
        .with_single_cert(chain, key)
        .map_err(|e| bad(&files.key, e))?;
    config.alpn_protocols = vec![b"h2".to_vec(), b"http/1.1".to_vec()];
    Ok(config)
}

fn stamps(files: &TlsFiles) -> Vec<Option<SystemTime>> {
    let mut paths = vec![&files.cert, &files.key];
    paths.extend(files.client_ca.iter());
    paths
        .into_iter()
        .map(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok())
        .collect()
}

/// The current acceptor, replaced when the files change.
pub struct Tls {
    files: TlsFiles,
    current: RwLock<(Vec<Option<SystemTime>>, TlsAcceptor)>,
}

impl std::fmt::Debug for Tls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tls").field("files", &self.files).finish()
    }
}

impl Tls {
    /// Loads the files (an error here stops the server from starting).
    pub fn new(files: TlsFiles) -> io::Result<Arc<Self>> {
        let stamp = stamps(&files);
        let acceptor = TlsAcceptor::from(Arc::new(load(&files)?));
        Ok(Arc::new(Tls {
            files,
            current: RwLock::new((stamp, acceptor)),
        }))
    }

    /// The acceptor for a new connection.
    pub fn acceptor(&self) -> TlsAcceptor {
        self.current
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .1
            .clone()
    }

    /// Reloads when a file's modification time changed. A file that does not load (a rotation
    /// caught half-written) keeps the old configuration and is tried again next time.
    /// Returns true when a new configuration was installed.
    pub fn reload_if_changed(&self) -> bool {
        let stamp = stamps(&self.files);
        if self.current.read().unwrap_or_else(|p| p.into_inner()).0 == stamp {
            return false;
        }
        match load(&self.files) {
            Ok(c) => {
                *self.current.write().unwrap_or_else(|p| p.into_inner()) =
                    (stamp, TlsAcceptor::from(Arc::new(c)));
                tracing::info!(cert = %self.files.cert.display(), "TLS certificate reloaded");
                true
            }
            Err(e) => {
                tracing::warn!(error = %e, "TLS files changed but do not load; keeping the old ones");
                false
            }
        }
    }

    /// How often the files are checked for rotation.
    pub const RELOAD_EVERY: Duration = Duration::from_secs(30);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rcgen::{BasicConstraints, CertificateParams, IsCa, Issuer, KeyPair, KeyUsagePurpose};
    use rustls::ClientConfig;
    use rustls_pki_types::ServerName;

    /// (CA PEM, server cert PEM, server key PEM) for `localhost`.
    fn pki() -> (String, String, String) {
        let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
        ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        ca.key_usages.push(KeyUsagePurpose::KeyCertSign);
        let ca_key = KeyPair::generate().unwrap();
        let ca_pem = ca.self_signed(&ca_key).unwrap().pem();
        let issuer = Issuer::new(ca, ca_key);
        let leaf = CertificateParams::new(vec!["localhost".to_string()]).unwrap();
        let key = KeyPair::generate().unwrap();
        let cert = leaf.signed_by(&key, &issuer).unwrap();
        (ca_pem, cert.pem(), key.serialize_pem())
    }

    /// Handshakes over an in-memory pipe with a client that trusts only `ca`.
    async fn handshake(tls: &Tls, ca: &str) -> bool {
        let mut roots = rustls::RootCertStore::empty();
        for c in CertificateDer::pem_slice_iter(ca.as_bytes()) {
            roots.add(c.unwrap()).unwrap();
        }
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let client = ClientConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()
            .unwrap()
            .with_root_certificates(roots)
            .with_no_client_auth();
        let (a, b) = tokio::io::duplex(64 << 10);
        let server = tls.acceptor();
        let connector = tokio_rustls::TlsConnector::from(Arc::new(client));
        let name = ServerName::try_from("localhost").unwrap();
        let (s, c) = tokio::join!(server.accept(a), connector.connect(name, b));
        s.is_ok() && c.is_ok()
    }

    #[tokio::test]
    async fn rotated_files_are_picked_up_and_broken_ones_keep_the_old() {
        let dir = std::env::temp_dir().join(format!("slopesteer-tls-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = TlsFiles {
            cert: dir.join("tls.crt"),
            key: dir.join("tls.key"),
            client_ca: None,
            client_optional: false,
        };
        let (ca1, cert1, key1) = pki();
        std::fs::write(&files.cert, &cert1).unwrap();
        std::fs::write(&files.key, &key1).unwrap();
        let tls = Tls::new(files.clone()).unwrap();
        assert!(handshake(&tls, &ca1).await);
        assert!(!tls.reload_if_changed(), "nothing changed");
        let (ca2, cert2, key2) = pki();
        assert!(!handshake(&tls, &ca2).await, "a client of the next CA");
        // A rotation caught half-written: the old certificate stays.
        std::fs::write(&files.cert, "-----BEGIN CERTIFICATE-----\ntrunc").unwrap();
        assert!(!tls.reload_if_changed());
        assert!(handshake(&tls, &ca1).await);
        // The complete rotation is picked up.
        std::thread::sleep(Duration::from_millis(20));
        std::fs::write(&files.cert, &cert2).unwrap();
        std::fs::write(&files.key, &key2).unwrap();
        assert!(tls.reload_if_changed());
        assert!(handshake(&tls, &ca2).await);
        assert!(!handshake(&tls, &ca1).await);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
