//! Serving an axum router over HTTP/1.1 with the bounds a server facing hostile clients
//! needs, shared by the studio (`crate::studio`) and the study server (`crate::study`).
//! `axum::serve` sets no timer, so hyper's header-read timeout never fires and a client
//! that sends half a request line (slowloris) holds its connection for ever. Here:
//!
//! - **headers** must arrive within [`HttpLimits::header_timeout`] (each request, the
//!   first byte of an idle keep-alive connection's next request included), or the
//!   connection is closed;
//! - **requests** (reading the body, the handler's work, a long poll) end within
//!   [`HttpLimits::request_timeout`], answered 408 when they do not;
//! - **connections** are at most [`HttpLimits::max_connections`] at once; one more is
//!   closed at once, before anything is read;
//! - **hosts and origins** ([`Hosts`]): a request whose `Host` is not a name this server
//!   answers to gets 421 (DNS rebinding), and a state-changing request (POST, PUT,
//!   DELETE, …) whose `Origin` is another site gets 403 (cross-site requests), before any
//!   handler runs.
//!
//! The secrets both servers take (the study's admin token, the studio's token) are read
//! and compared here too ([`presented_token`], [`same_secret`], [`random_token`]).

use axum::extract::Request;
use axum::http::uri::Authority;
use axum::http::{header, HeaderMap, Method, StatusCode, Uri};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use std::net::IpAddr;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

/// How long and how many (defaults: 10 s for headers, 60 s a request, 1024 connections).
#[derive(Debug, Clone, Copy)]
pub struct HttpLimits {
    /// Time a request's headers (and an idle keep-alive connection's next request) have to arrive
    /// before the connection is closed.
    pub header_timeout: Duration,
    /// Time a whole request (body, handler, long poll) has before it is answered 408.
    pub request_timeout: Duration,
    /// Connections served at once; one more is closed before anything is read.
    pub max_connections: usize,
}

impl Default for HttpLimits {
    fn default() -> Self {
        HttpLimits {
            header_timeout: Duration::from_secs(10),
            request_timeout: Duration::from_secs(60),
            max_connections: 1024,
        }
    }
}

/// How a server words a refusal of [`Hosts`] (the studio answers JSON, the study HTML):
/// the status and a one-line reason.
pub type Refuse = fn(StatusCode, &str) -> Response;

/// Serve `router` on `listener` until the task is dropped; fails only when accepting
/// cannot go on. Requests for a host `hosts` does not allow, and state-changing requests
/// from another site, are answered by `refuse` and never reach `router`.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: HttpLimits,
    hosts: &Hosts,
    refuse: Refuse,
) -> std::io::Result<()> {
    let request_timeout = limits.request_timeout;
    let hosts = Arc::new(hosts.bound_to(listener.local_addr()?.ip()));
    let router = router
        .layer(axum::middleware::from_fn(
            move |req: Request, next: Next| bounded(req, next, request_timeout),
        ))
        .layer(axum::middleware::from_fn(
            move |req: Request, next: Next| {
                let hosts = hosts.clone();
                async move {
                    match hosts.refusal(req.method(), req.uri(), req.headers()) {
                        Some((status, reason)) => refuse(status, &reason),
                        None => next.run(req).await,
                    }
                }
            },
        ));
    let permits = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    loop {
        let stream = match listener.accept().await {
            Ok((stream, _)) => stream,
            // Out of descriptors, a reset before accept: only that connection is lost;
            // back off briefly so a storm does not spin.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(5)).await;
                continue;
            }
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            drop(stream);
            continue;
        };
        let service = TowerToHyperService::new(router.clone());
        tokio::spawn(async move {
            let connection = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(limits.header_timeout)
                .serve_connection(TokioIo::new(stream), service);
            // A connection that fails (reset, timeout, garbage) ends alone.
            let _ = connection.await;
            drop(permit);
        });
    }
}

async fn bounded(req: Request, next: Next, limit: Duration) -> Response {
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(response) => response,
        Err(_) => (
            axum::http::StatusCode::REQUEST_TIMEOUT,
            [(axum::http::header::CONTENT_TYPE, "application/json")],
            serde_json::json!({
                "error": format!("the request took longer than {} s", limit.as_secs_f64())
            })
            .to_string(),
        )
            .into_response(),
    }
}

/// The `Host` names a server answers to, and so the origins whose state-changing requests
/// it takes. Always: `localhost`, the loopback addresses (`127.0.0.1`, `[::1]`), and the
/// address the server is bound to (any IP address when it is bound to all of them,
/// `0.0.0.0` or `[::]`: an address typed in the browser cannot be rebound), with or
/// without a port; plus the names given with `--allowed-host`.
#[derive(Debug, Clone, Default)]
pub struct Hosts {
    /// Names given with `--allowed-host` (lower case, no port), e.g. the name of a
    /// reverse proxy or of the machine.
    pub names: Vec<String>,
    bound: Option<IpAddr>,
}

/// Why a `--allowed-host` value is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{0}' is not a host name (letters, digits, '-' and '.', no port, no scheme)")]
pub struct BadHostName(pub String);

impl Hosts {
    /// The loopback names and `names` (checked: host names or IP addresses, no port).
    pub fn new(names: &[String]) -> Result<Hosts, BadHostName> {
        let checked = names
            .iter()
            .map(|n| {
                let lower = n.trim().to_ascii_lowercase();
                let plain = !lower.is_empty()
                    && lower.len() <= 253
                    && lower
                        .bytes()
                        .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'.');
                let literal = lower
                    .strip_prefix('[')
                    .and_then(|x| x.strip_suffix(']'))
                    .is_some_and(|x| x.parse::<std::net::Ipv6Addr>().is_ok());
                if plain || literal {
                    Ok(lower)
                } else {
                    Err(BadHostName(n.clone()))
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Hosts {
            names: checked,
            bound: None,
        })
    }

    fn bound_to(&self, ip: IpAddr) -> Hosts {
        Hosts {
            names: self.names.clone(),
            bound: Some(ip),
        }
    }

    /// Whether `host` (a host name or IP literal, no port) is one this server answers to.
    pub fn allows(&self, host: &str) -> bool {
        let host = host.to_ascii_lowercase();
        if host == "localhost" || self.names.contains(&host) {
            return true;
        }
        let literal = host
            .strip_prefix('[')
            .and_then(|x| x.strip_suffix(']'))
            .unwrap_or(&host);
        match literal.parse::<IpAddr>() {
            Ok(ip) => ip.is_loopback() || self.bound.is_some_and(|b| b == ip || b.is_unspecified()),
            Err(_) => false,
        }
    }

    /// Why the request is refused, if it is: 400 without a host, 421 for a host this
    /// server does not answer to, 403 for a state-changing request from another site.
    pub fn refusal(
        &self,
        method: &Method,
        uri: &Uri,
        headers: &HeaderMap,
    ) -> Option<(StatusCode, String)> {
        let hosts: Vec<&str> = headers
            .get_all(header::HOST)
            .iter()
            .map(|v| v.to_str().unwrap_or("\u{fffd}"))
            .collect();
        let target = uri.authority().map(Authority::as_str);
        if target.is_none() && hosts.is_empty() {
            return Some((
                StatusCode::BAD_REQUEST,
                "the request has no Host header".into(),
            ));
        }
        if hosts.len() > 1 {
            return Some((
                StatusCode::BAD_REQUEST,
                "the request has two Host headers".into(),
            ));
        }
        let misdirected = |h: &str| {
            Some((
                StatusCode::MISDIRECTED_REQUEST,
                format!(
                    "Host '{}' is not a name this server answers to (localhost, its address, \
                     or one given with --allowed-host)",
                    h.escape_default()
                ),
            ))
        };
        let mut request_host = None;
        for h in target.into_iter().chain(hosts.iter().copied()) {
            match h.parse::<Authority>() {
                Ok(a) if !h.contains('@') && self.allows(a.host()) => {
                    request_host.get_or_insert((a.host().to_ascii_lowercase(), a.port_u16()));
                }
                _ => return misdirected(h),
            }
        }
        if method.is_safe() {
            return None;
        }
        let origin = headers.get(header::ORIGIN)?;
        let text = origin.to_str().unwrap_or("\u{fffd}");
        let cross = || {
            Some((
                StatusCode::FORBIDDEN,
                format!(
                    "Origin '{}' is another site: only this server's own pages may change \
                     anything",
                    text.escape_default()
                ),
            ))
        };
        let Some((scheme, rest)) = text.split_once("://") else {
            return cross();
        };
        let Ok(authority) = rest.parse::<Authority>() else {
            return cross();
        };
        let default_port = match scheme.to_ascii_lowercase().as_str() {
            "http" => 80,
            "https" => 443,
            _ => return cross(),
        };
        let host = authority.host().to_ascii_lowercase();
        if authority.as_str() != rest || authority.as_str().contains('@') {
            return cross();
        }
        // The proxy's name: its origin is https://name, whatever port reaches us.
        if self.names.contains(&host) {
            return None;
        }
        // This server speaks plain HTTP: its own pages' origin is http://HOST[:PORT].
        let same = default_port == 80
            && request_host.is_some_and(|(h, port)| {
                h == host && port.unwrap_or(80) == authority.port_u16().unwrap_or(80)
            });
        if same {
            None
        } else {
            cross()
        }
    }
}

/// The secrets a request presents: an `Authorization: Bearer …` header and `?token=…`
/// query parameters.
pub fn presented_token(uri: &Uri, headers: &HeaderMap) -> Vec<String> {
    let bearer = headers
        .get_all(header::AUTHORIZATION)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .filter_map(|v| v.strip_prefix("Bearer "))
        .map(|t| t.trim().to_string());
    let query = axum::extract::Query::<Vec<(String, String)>>::try_from_uri(uri)
        .map(|q| q.0)
        .unwrap_or_default()
        .into_iter()
        .filter(|(k, _)| k == "token")
        .map(|(_, v)| v);
    bearer.chain(query).collect()
}

/// Whether the request presents `secret` ([`presented_token`]).
pub fn presents(uri: &Uri, headers: &HeaderMap, secret: &str) -> bool {
    presented_token(uri, headers)
        .iter()
        .any(|t| same_secret(t, secret))
}

/// `uri` without its `token` query parameters (handlers refuse parameters they do not know).
pub fn without_token(uri: &Uri) -> Uri {
    let Some(query) = uri.query() else {
        return uri.clone();
    };
    let kept: Vec<&str> = query
        .split('&')
        .filter(|pair| !pair.is_empty() && *pair != "token" && !pair.starts_with("token="))
        .collect();
    let path = if kept.is_empty() {
        uri.path().to_string()
    } else {
        format!("{}?{}", uri.path(), kept.join("&"))
    };
    let mut parts = uri.clone().into_parts();
    parts.path_and_query = path.parse().ok();
    Uri::from_parts(parts).unwrap_or_else(|_| uri.clone())
}

/// Equal strings, compared in time independent of where they differ.
pub fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// 128 random bits from the operating system, as 32 lower-case hex digits (the study's
/// participant ids and admin token, the studio's token).
pub fn random_token() -> Result<String, getrandom::Error> {
    let mut b = [0u8; 16];
    getrandom::fill(&mut b)?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ask(hosts: &Hosts, method: &str, host: &str, origin: Option<&str>) -> Option<u16> {
        let mut headers = HeaderMap::new();
        headers.insert(header::HOST, host.parse().unwrap());
        if let Some(o) = origin {
            headers.insert(header::ORIGIN, o.parse().unwrap());
        }
        let method: Method = method.parse().unwrap();
        hosts
            .refusal(&method, &"/x".parse().unwrap(), &headers)
            .map(|(s, _)| s.as_u16())
    }

    #[test]
    fn hosts_and_origins() {
        let h = Hosts::new(&["studio.example.org".into()])
            .unwrap()
            .bound_to("192.168.1.5".parse().unwrap());
        for ok in [
            "localhost",
            "localhost:8080",
            "LocalHost:1",
            "127.0.0.1",
            "127.0.0.1:8080",
            "[::1]",
            "[::1]:8080",
            "192.168.1.5:8080",
            "studio.example.org",
        ] {
            assert_eq!(ask(&h, "GET", ok, None), None, "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8080",
            "localhost.evil.example",
            "192.168.1.6",
            "localhost@evil.example",
        ] {
            assert_eq!(ask(&h, "GET", bad, None), Some(421), "{bad}");
        }
        let any = Hosts::default().bound_to("0.0.0.0".parse().unwrap());
        assert_eq!(ask(&any, "GET", "10.0.0.7:8090", None), None);
        assert_eq!(ask(&any, "GET", "evil.example", None), Some(421));
        // Origins: the same origin, the proxy's name; not another site, port or scheme.
        let same = Some("http://127.0.0.1:8080");
        assert_eq!(ask(&h, "POST", "127.0.0.1:8080", same), None);
        assert_eq!(ask(&h, "POST", "127.0.0.1:8080", None), None);
        assert_eq!(
            ask(&h, "GET", "127.0.0.1:8080", Some("http://evil.example")),
            None
        );
        assert_eq!(
            ask(
                &h,
                "POST",
                "127.0.0.1:8080",
                Some("https://studio.example.org")
            ),
            None
        );
        for bad in [
            "http://evil.example",
            "http://127.0.0.1:3000",
            "http://localhost:8080",
            "null",
            "file://",
            "ftp://127.0.0.1:8080",
            "http://127.0.0.1:8080/path",
            "https://127.0.0.1:8080",
        ] {
            assert_eq!(
                ask(&h, "POST", "127.0.0.1:8080", Some(bad)),
                Some(403),
                "{bad}"
            );
            assert_eq!(
                ask(&h, "DELETE", "127.0.0.1:8080", Some(bad)),
                Some(403),
                "{bad}"
            );
        }
        assert!(Hosts::new(&["bad/name".into()]).is_err());
        assert!(Hosts::new(&["name:80".into()]).is_err());
    }

    #[test]
    fn tokens_are_read_from_the_header_and_the_query_and_stripped() {
        let uri: Uri = "/api/x?t=1&token=abc&u=2".parse().unwrap();
        let mut headers = HeaderMap::new();
        assert!(presents(&uri, &headers, "abc"));
        assert!(!presents(&"/api/x?t=1".parse().unwrap(), &headers, "abc"));
        headers.insert(header::AUTHORIZATION, "Bearer xyz".parse().unwrap());
        assert!(presents(&"/api/x".parse().unwrap(), &headers, "xyz"));
        assert_eq!(without_token(&uri).to_string(), "/api/x?t=1&u=2");
        assert_eq!(
            without_token(&"/a?token=1".parse().unwrap()).to_string(),
            "/a"
        );
        assert!(same_secret("abc", "abc") && !same_secret("abc", "abd"));
        assert_eq!(random_token().unwrap().len(), 32);
    }
}
