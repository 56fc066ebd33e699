//! The web page for people: a single-page application at `/`, its files embedded in
//! the binary, talking only to the public HTTP API with `fetch` (so it is also the front-end
//! example). Its plotting library is Apache ECharts 6.1.0, vendored from the npm registry under
//! `web/vendor/` with its licence and notice; nothing is loaded from elsewhere, and the
//! Content-Security-Policy says so to the browser.

use axum::Router;
use axum::extract::Path;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

/// (name under `/web/`, media type, bytes).
const FILES: [(&str, &str, &[u8]); 7] = [
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/app.js"),
    ),
    (
        "app.css",
        "text/css; charset=utf-8",
        include_bytes!("../../web/app.css"),
    ),
    (
        "echarts.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../web/vendor/echarts.min.js"),
    ),
    (
        "echarts-LICENSE.txt",
        "text/plain; charset=utf-8",
        include_bytes!("../../web/vendor/echarts-LICENSE.txt"),
    ),
    (
        "echarts-NOTICE.txt",
        "text/plain; charset=utf-8",
        include_bytes!("../../web/vendor/echarts-NOTICE.txt"),
    ),
    // The terrain view's bundled example DEM (the README's terrain example).
    (
        "example-dem.tif",
        "image/tiff",
        include_bytes!("../../examples/terrain/dem.tif"),
    ),
    (
        "example-route.json",
        "application/json",
        include_bytes!("../../examples/terrain/route_request.json"),
    ),
];

const INDEX: &str = include_str!("../../web/index.html");

/// Same-origin only: scripts, styles, images, `fetch` (no request leaves the
/// service's origin).
const CSP: &str = "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; \
                   script-src 'self'; connect-src 'self'; frame-ancestors 'none'";

fn with_headers(mut r: Response, media: &str, cache: &str) -> Response {
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_str(media).expect("static media type"),
    );
    h.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_str(cache).expect("static"),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CSP),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    r
}

async fn index() -> Response {
    with_headers(
        INDEX.into_response(),
        "text/html; charset=utf-8",
        "no-cache",
    )
}

async fn file(Path(name): Path<String>) -> Response {
    match FILES.iter().find(|(n, _, _)| *n == name) {
        Some((_, media, bytes)) => with_headers(bytes.into_response(), media, "max-age=300"),
        None => crate::wire::ServiceError::new(
            crate::wire::ErrorKind::NotFound,
            format!("no file /web/{name}"),
        )
        .into_response(),
    }
}

/// `/` and `/web/{file}`.
pub fn routes() -> Router {
    Router::new()
        .route("/", get(index))
        .route("/web/{file}", get(file))
}
