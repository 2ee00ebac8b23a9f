//! The live link (E-Lumination's analyser → Renderer socket): one light document per TCP
//! connection, read to end of file, answered with one line.
//!
//! - `ok: SUMMARY\n` when the document is a light XML or JSON document the front door reads
//!   (`read_lighting_bytes`); it becomes the studio's current document.
//! - `error: CAUSE\n` otherwise: malformed, too large (past [`Limits::max_document`] the
//!   connection is answered at once, without reading the rest), too slow (no bytes for
//!   [`Limits::idle_timeout`], or not done within [`Limits::total_timeout`]: a slowloris
//!   cannot hold a connection), or too many connections at once
//!   ([`Limits::max_connections`]).
//!
//! When the studio has a token, a document's first line must be `token: TOKEN`; without
//! it, or with another one, the answer is `error: unauthorised …` at once, before the rest
//! is read, and nothing is stored. A studio without a token ignores such a line.
//!
//! A sender ends its document by closing its side of the connection (a half-close:
//! `shutdown(Write)`), then reads the answer. Every connection runs on its own task: a slow
//! or hostile sender never blocks another.

use super::{summary, Limits, Studio};
use std::sync::Arc;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio::time::{timeout_at, Instant};

/// Serve the link on `listener` until the task is dropped. `log` receives one line per
/// refused document (the studio prints them).
pub async fn serve(
    listener: TcpListener,
    studio: Arc<Studio>,
    limits: Limits,
    token: Option<String>,
    log: Arc<dyn Fn(String) + Send + Sync>,
) {
    let token: Option<Arc<str>> = token.map(Arc::from);
    let permits = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    loop {
        let Ok((mut stream, peer)) = listener.accept().await else {
            // A failed accept (out of descriptors, a reset before accept) ends only that
            // connection; back off briefly so a storm does not spin.
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
            continue;
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            let log = log.clone();
            tokio::spawn(async move {
                let _ = stream
                    .write_all(b"error: too many connections, try again\n")
                    .await;
                log(format!("{peer}: refused, too many connections"));
            });
            continue;
        };
        let studio = studio.clone();
        let log = log.clone();
        let token = token.clone();
        tokio::spawn(async move {
            let answer = handle(&mut stream, &studio, &limits, token.as_deref()).await;
            if let Err(cause) = &answer {
                log(format!("{peer}: {cause}"));
            }
            let line = match answer {
                Ok(summary) => format!("ok: {summary}\n"),
                Err(cause) => format!("error: {cause}\n"),
            };
            let _ = stream.write_all(line.as_bytes()).await;
            let _ = stream.shutdown().await;
            drop(permit);
        });
    }
}

/// The longest first line a token may come on.
const MAX_TOKEN_LINE: usize = 1024;

/// The refusal of a document without the studio's token.
pub const UNAUTHORISED: &str =
    "unauthorised (the first line must be `token: TOKEN`: elum analyze --send ADDR --token TOKEN)";

/// The token of a first line `token: TOKEN` (`line` without its newline).
fn token_of(line: &[u8]) -> Option<&str> {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    std::str::from_utf8(line.strip_prefix(b"token:")?)
        .ok()
        .map(str::trim)
}

/// The document without a leading `token: …` line.
fn without_token_line(doc: &[u8]) -> &[u8] {
    match doc.iter().position(|&b| b == b'\n') {
        Some(nl) if token_of(&doc[..nl]).is_some() => &doc[nl + 1..],
        // The token line alone: no document.
        None if token_of(doc).is_some() => &[],
        _ => doc,
    }
}

/// Read one document and accept it; the summary, or the cause of the refusal.
async fn handle(
    stream: &mut TcpStream,
    studio: &Studio,
    limits: &Limits,
    token: Option<&str>,
) -> Result<String, String> {
    let deadline = Instant::now() + limits.total_timeout;
    let mut doc = Vec::new();
    let mut buf = vec![0u8; 64 * 1024];
    // The token is checked on the first line, before the rest is read.
    let check = |line: &[u8]| match (token, token_of(line)) {
        (Some(want), Some(got)) if crate::common::serving::same_secret(want, got) => Ok(()),
        _ => Err(UNAUTHORISED.to_string()),
    };
    let mut verified = token.is_none();
    loop {
        let idle = Instant::now() + limits.idle_timeout;
        let read = timeout_at(idle.min(deadline), stream.read(&mut buf)).await;
        let n = match read {
            Err(_) if Instant::now() >= deadline => {
                return Err(format!(
                    "the document did not arrive within {} s",
                    limits.total_timeout.as_secs_f64()
                ))
            }
            Err(_) => {
                return Err(format!(
                    "no data for {} s (end the document by closing the connection's write side)",
                    limits.idle_timeout.as_secs_f64()
                ))
            }
            Ok(Err(e)) => {
                return Err(format!(
                    "cannot read: {}",
                    crate::common::io_cause::io_cause(&e)
                ))
            }
            Ok(Ok(n)) => n,
        };
        if n == 0 {
            break;
        }
        if doc.len() + n > limits.max_document {
            return Err(format!(
                "the document is larger than {} MiB",
                limits.max_document / (1024 * 1024)
            ));
        }
        doc.extend_from_slice(&buf[..n]);
        if !verified {
            match doc.iter().position(|&b| b == b'\n') {
                Some(nl) => {
                    check(&doc[..nl])?;
                    verified = true;
                }
                None if doc.len() > MAX_TOKEN_LINE => check(b"")?,
                None => {}
            }
        }
    }
    if !verified {
        check(&doc)?;
    }
    let doc = without_token_line(&doc);
    if doc.is_empty() {
        return Err("empty document".into());
    }
    match crate::read_lighting_bytes("document", doc) {
        Ok(lighting) => {
            let line = summary(&lighting);
            studio.accept(lighting);
            Ok(line)
        }
        // The front door names the file: here it is "document: cause"; keep the cause.
        Err(e) => {
            let text = e.to_string();
            Err(text
                .strip_prefix("document: ")
                .unwrap_or(&text)
                .replace('\n', " "))
        }
    }
}

/// Send one document to a studio at `address` and return its answer line (without the
/// newline). What `elum analyze --send` does.
pub fn send(address: &str, document: &[u8], wait: std::time::Duration) -> std::io::Result<String> {
    use std::io::{Read, Write};
    use std::net::ToSocketAddrs;
    let mut last = None;
    let mut stream = None;
    for a in address.to_socket_addrs()? {
        match std::net::TcpStream::connect_timeout(&a, wait) {
            Ok(s) => {
                stream = Some(s);
                break;
            }
            Err(e) => last = Some(e),
        }
    }
    let mut stream = stream.ok_or_else(|| {
        last.unwrap_or_else(|| std::io::Error::other("the address resolves to nothing"))
    })?;
    stream.set_write_timeout(Some(wait))?;
    stream.set_read_timeout(Some(wait))?;
    stream.write_all(document)?;
    stream.shutdown(std::net::Shutdown::Write)?;
    let mut answer = String::new();
    stream.take(64 * 1024).read_to_string(&mut answer)?;
    Ok(answer.trim_end().to_string())
}
