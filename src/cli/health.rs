//! `antisway health [--url URL] [--ready]`: asks a running daemon (or simulator) whether it
//! is alive, for Docker's HEALTHCHECK and compose's `service_healthy`, with no curl in the
//! image. Exit 0 when `/healthz` answers 200 `ok` (`--ready`: `/readyz` answers 200), 1
//! otherwise with one line saying why.
//!
//! Without `--url` the address is the settings' `telemetry.bind` (same layering as
//! `antisway run`: `--config`, `/etc/antisway/antisway.toml`, `ANTISWAY__TELEMETRY__BIND`),
//! with an unspecified address (`0.0.0.0`, `::`) asked on loopback.

use std::io::{Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use super::UsageError;

#[derive(Debug, Args)]
pub struct HealthArgs {
    /// URL to ask, `http://HOST:PORT/PATH` (default: telemetry.bind of the settings, path
    /// /healthz, or /readyz with --ready).
    #[arg(long, value_name = "URL")]
    pub url: Option<String>,
    /// Ask /readyz (anti-sway working: PLC connected, cycling, not in FAULT) instead of
    /// /healthz (the process serves HTTP).
    #[arg(long)]
    pub ready: bool,
    /// Settings file whose telemetry.bind is asked (ignored with --url).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Give up after this many milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 2000)]
    pub timeout_ms: u64,
}

/// A parsed `http://host:port/path`.
#[derive(Debug, PartialEq, Eq)]
pub(crate) struct Target {
    pub host: String,
    pub port: u16,
    pub path: String,
}

pub(crate) fn parse_url(url: &str) -> Result<Target, String> {
    let rest = url
        .strip_prefix("http://")
        .ok_or_else(|| format!("--url {url:?}: only http:// URLs are supported"))?;
    let (authority, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/healthz"),
    };
    let (host, port) = if let Some(v6) = authority.strip_prefix('[') {
        let (h, p) = v6
            .split_once("]:")
            .ok_or_else(|| format!("--url {url:?}: expected [v6addr]:port"))?;
        (h, p)
    } else {
        authority
            .rsplit_once(':')
            .ok_or_else(|| format!("--url {url:?}: expected host:port"))?
    };
    let port = port
        .parse::<u16>()
        .map_err(|e| format!("--url {url:?}: bad port {port:?} ({e})"))?;
    if host.is_empty() {
        return Err(format!("--url {url:?}: no host"));
    }
    Ok(Target {
        host: host.to_owned(),
        port,
        path: path.to_owned(),
    })
}

/// The address to ask for a server bound to `bind`: an unspecified address is asked on the
/// loopback of the same family.
pub(crate) fn local_target(bind: SocketAddr) -> SocketAddr {
    let ip = match bind.ip() {
        IpAddr::V4(v4) if v4.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(v6) if v6.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
        ip => ip,
    };
    SocketAddr::new(ip, bind.port())
}

/// One HTTP/1.1 GET: (status, body), or why it failed.
pub(crate) fn get(target: &Target, timeout: Duration) -> Result<(u16, String), String> {
    let addr = (target.host.as_str(), target.port)
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {}: {e}", target.host))?
        .next()
        .ok_or_else(|| format!("{} has no address", target.host))?;
    let mut s = TcpStream::connect_timeout(&addr, timeout)
        .map_err(|e| format!("no answer from {addr}: {e}"))?;
    s.set_read_timeout(Some(timeout))
        .and_then(|()| s.set_write_timeout(Some(timeout)))
        .map_err(|e| format!("{addr}: {e}"))?;
    write!(
        s,
        "GET {} HTTP/1.1\r\nHost: {}:{}\r\nConnection: close\r\n\r\n",
        target.path, target.host, target.port
    )
    .map_err(|e| format!("{addr}: cannot send the request: {e}"))?;
    let mut buf = Vec::new();
    s.take(64 * 1024)
        .read_to_end(&mut buf)
        .map_err(|e| format!("{addr}: no complete answer: {e}"))?;
    let text = String::from_utf8_lossy(&buf);
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse::<u16>().ok())
        .ok_or_else(|| format!("{addr}: not an HTTP answer"))?;
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .trim()
        .to_owned();
    Ok((status, body))
}

pub fn run(args: HealthArgs) -> anyhow::Result<()> {
    let path = if args.ready { "/readyz" } else { "/healthz" };
    let target = match &args.url {
        Some(url) => parse_url(url).map_err(UsageError)?,
        None => {
            let s = super::check_config::load(args.config.as_deref())?.settings;
            let bind: SocketAddr = s.telemetry.bind.parse().map_err(|e| {
                UsageError(format!(
                    "telemetry.bind: {:?} is not an ip:port address ({e})",
                    s.telemetry.bind
                ))
            })?;
            let a = local_target(bind);
            Target {
                host: a.ip().to_string(),
                port: a.port(),
                path: path.to_owned(),
            }
        }
    };
    let timeout = Duration::from_millis(args.timeout_ms.clamp(1, 60_000));
    let (status, body) = get(&target, timeout).map_err(|e| anyhow::anyhow!("unhealthy: {e}"))?;
    let ok = status == 200 && (target.path != "/healthz" || body == "ok");
    if !ok {
        anyhow::bail!(
            "unhealthy: http://{}:{}{} answered {status} {body:?}",
            target.host,
            target.port,
            target.path
        );
    }
    println!("{body}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_parse() {
        assert_eq!(
            parse_url("http://127.0.0.1:9187/healthz"),
            Ok(Target {
                host: "127.0.0.1".into(),
                port: 9187,
                path: "/healthz".into()
            })
        );
        assert_eq!(
            parse_url("http://[::1]:9188").map(|t| (t.host, t.port, t.path)),
            Ok(("::1".into(), 9188, "/healthz".into()))
        );
        assert!(parse_url("https://x:1/").is_err());
        assert!(parse_url("http://x/").is_err());
        assert!(parse_url("http://x:99999/").is_err());
    }

    #[test]
    fn an_unspecified_bind_is_asked_on_loopback() {
        let a = |s: &str| s.parse::<SocketAddr>().unwrap_or_else(|_| unreachable!());
        assert_eq!(local_target(a("0.0.0.0:9187")), a("127.0.0.1:9187"));
        assert_eq!(local_target(a("[::]:9187")), a("[::1]:9187"));
        assert_eq!(local_target(a("10.1.2.3:9187")), a("10.1.2.3:9187"));
    }
}
