//! A tiny, strict HTTP/1.1 request parser and response writer: GET (and HEAD) only, no
//! bodies, at most [`MAX_HEAD`] bytes of request line and headers, one request per
//! connection (`Connection: close`). Anything else is refused with a status and a
//! one-line message, never a panic.

use std::collections::BTreeMap;
use std::io::{self, BufRead, Write};

/// The most bytes of request line plus headers (and the final blank line) we read.
pub const MAX_HEAD: usize = 8 * 1024;
/// The most query parameters a request may carry.
pub const MAX_PARAMS: usize = 16;

/// A parsed request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// `GET` or `HEAD`.
    pub method: String,
    /// The path, exactly as sent (not percent-decoded: routes compare it to fixed
    /// strings, so `%2e%2e` is just an unknown path).
    pub path: String,
    /// The query parameters, percent-decoded; each name at most once.
    pub query: BTreeMap<String, String>,
}

/// A refused request: its status and a one-line reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    /// HTTP status code.
    pub status: u16,
    /// One line, no trailing newline.
    pub msg: String,
}

fn refuse(status: u16, msg: impl Into<String>) -> Refusal {
    Refusal {
        status,
        msg: msg.into(),
    }
}

/// Reads one request head from `r` (at most [`MAX_HEAD`] bytes) and parses it.
///
/// # Errors
/// A [`Refusal`]: 400 malformed, 405 not GET/HEAD, 413 a body, 414/431 too long, 505 not
/// HTTP/1.x; 408 when the peer closed or timed out before the head was complete.
pub fn read_request(r: &mut impl BufRead) -> Result<Request, Refusal> {
    let mut head = Vec::with_capacity(1024);
    loop {
        let before = head.len();
        let limit = (MAX_HEAD + 1 - before) as u64;
        let n = io::Read::take(&mut *r, limit)
            .read_until(b'\n', &mut head)
            .map_err(|e| refuse(408, format!("reading the request: {e}")))?;
        if head.len() > MAX_HEAD {
            return Err(refuse(431, format!("request head over {MAX_HEAD} bytes")));
        }
        if n == 0 || !head.ends_with(b"\n") {
            return Err(refuse(408, "incomplete request"));
        }
        let line = &head[before..];
        if line == b"\r\n" || line == b"\n" {
            break;
        }
    }
    parse_head(&head)
}

/// Parses a complete request head (request line, headers, blank line).
///
/// # Errors
/// As [`read_request`].
pub fn parse_head(head: &[u8]) -> Result<Request, Refusal> {
    if head.len() > MAX_HEAD {
        return Err(refuse(431, format!("request head over {MAX_HEAD} bytes")));
    }
    let text = std::str::from_utf8(head).map_err(|_| refuse(400, "request head is not UTF-8"))?;
    let mut lines = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l));
    let first = lines.next().unwrap_or_default();
    let mut parts = first.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(refuse(400, "malformed request line"));
    };
    if version != "HTTP/1.1" && version != "HTTP/1.0" {
        return Err(refuse(505, "only HTTP/1.0 and HTTP/1.1 are spoken here"));
    }
    if method != "GET" && method != "HEAD" {
        return Err(refuse(
            405,
            format!("method {method} not allowed: GET only"),
        ));
    }
    if !target.starts_with('/') || !target.bytes().all(|b| b.is_ascii_graphic()) {
        return Err(refuse(400, "malformed request target"));
    }
    for line in lines {
        if line.is_empty() {
            continue;
        }
        let Some((name, value)) = line.split_once(':') else {
            return Err(refuse(400, "malformed header line"));
        };
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_graphic()) {
            return Err(refuse(400, "malformed header name"));
        }
        let value = value.trim();
        if name.eq_ignore_ascii_case("content-length") && value != "0" {
            return Err(refuse(413, "request bodies are not accepted"));
        }
        if name.eq_ignore_ascii_case("transfer-encoding") {
            return Err(refuse(413, "request bodies are not accepted"));
        }
    }
    let (path, qs) = target.split_once('?').unwrap_or((target, ""));
    Ok(Request {
        method: method.to_string(),
        path: path.to_string(),
        query: parse_query(qs)?,
    })
}

fn parse_query(qs: &str) -> Result<BTreeMap<String, String>, Refusal> {
    let mut q = BTreeMap::new();
    for pair in qs.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
        let (k, v) = (decode(k)?, decode(v)?);
        if q.len() >= MAX_PARAMS {
            return Err(refuse(
                400,
                format!("more than {MAX_PARAMS} query parameters"),
            ));
        }
        if q.insert(k.clone(), v).is_some() {
            return Err(refuse(400, format!("query parameter '{k}' given twice")));
        }
    }
    Ok(q)
}

/// Percent-decodes a query component (`+` is a space); the result must be UTF-8.
fn decode(s: &str) -> Result<String, Refusal> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = b
                    .get(i + 1..i + 3)
                    .and_then(|h| std::str::from_utf8(h).ok())
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                    .ok_or_else(|| refuse(400, "bad percent escape in the query"))?;
                out.push(hex);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).map_err(|_| refuse(400, "query is not UTF-8"))
}

/// A response: status, content type, extra headers, body.
#[derive(Debug, Clone)]
pub struct Response {
    /// HTTP status code.
    pub status: u16,
    /// `Content-Type`.
    pub content_type: &'static str,
    /// Extra headers (name, value).
    pub headers: Vec<(&'static str, String)>,
    /// The body.
    pub body: Vec<u8>,
}

impl Response {
    /// 200 with a body.
    pub fn ok(content_type: &'static str, body: Vec<u8>) -> Response {
        Response {
            status: 200,
            content_type,
            headers: Vec::new(),
            body,
        }
    }

    /// An error: the status and a one-line plain-text message.
    pub fn error(status: u16, msg: &str) -> Response {
        let line = msg.lines().next().unwrap_or_default();
        Response {
            status,
            content_type: "text/plain; charset=utf-8",
            headers: Vec::new(),
            body: format!("{line}\n").into_bytes(),
        }
    }

    /// The body as text (tests and messages).
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// Writes the response (no body for `HEAD`), with `Connection: close`.
    ///
    /// # Errors
    /// The socket's.
    pub fn write_to(&self, w: &mut impl Write, head_only: bool) -> io::Result<()> {
        let mut h = format!(
            "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nConnection: close\r\n\
             Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n\
             Referrer-Policy: no-referrer\r\n",
            self.status,
            reason(self.status),
            self.content_type,
            self.body.len()
        );
        for (k, v) in &self.headers {
            h.push_str(&format!("{k}: {v}\r\n"));
        }
        h.push_str("\r\n");
        w.write_all(h.as_bytes())?;
        if !head_only {
            w.write_all(&self.body)?;
        }
        w.flush()
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        505 => "HTTP Version Not Supported",
        _ => "Unknown",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Request, Refusal> {
        read_request(&mut io::Cursor::new(s.as_bytes().to_vec()))
    }

    #[test]
    fn parses_a_get_with_a_query() {
        let r =
            parse("GET /api/segment?t=ab&k=5&feature=sdf%20x HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        assert_eq!(r.path, "/api/segment");
        assert_eq!(r.query["k"], "5");
        assert_eq!(r.query["feature"], "sdf x");
    }

    #[test]
    fn refuses_what_is_not_a_plain_get() {
        let st = |s: &str| parse(s).unwrap_err().status;
        assert_eq!(st("POST / HTTP/1.1\r\n\r\n"), 405);
        assert_eq!(st("GET / HTTP/2\r\n\r\n"), 505);
        assert_eq!(st("GET /  HTTP/1.1\r\n\r\n"), 400);
        assert_eq!(st("GET x HTTP/1.1\r\n\r\n"), 400);
        assert_eq!(st("GET / HTTP/1.1\r\nContent-Length: 5\r\n\r\nhello"), 413);
        assert_eq!(
            st("GET / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n"),
            413
        );
        assert_eq!(st("GET / HTTP/1.1\r\nno colon\r\n\r\n"), 400);
        assert_eq!(st("GET /?a=1&a=2 HTTP/1.1\r\n\r\n"), 400);
        assert_eq!(st("GET /?a=%zz HTTP/1.1\r\n\r\n"), 400);
        assert_eq!(st("GET /?a=%ff HTTP/1.1\r\n\r\n"), 400);
        assert_eq!(st("GET / HTTP/1.1\r\nHost: x\r\n"), 408);
        assert_eq!(st(""), 408);
    }

    #[test]
    fn refuses_oversize_heads_without_reading_on() {
        let big = format!("GET / HTTP/1.1\r\nX: {}\r\n\r\n", "a".repeat(MAX_HEAD));
        assert_eq!(parse(&big).unwrap_err().status, 431);
        let long_target = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(MAX_HEAD));
        assert_eq!(parse(&long_target).unwrap_err().status, 431);
        // an endless header stream stops at the limit
        let mut endless = io::Cursor::new(
            std::iter::once("GET / HTTP/1.1\r\n".to_string())
                .chain(std::iter::repeat_n("X-A: b\r\n".to_string(), 10_000))
                .collect::<String>()
                .into_bytes(),
        );
        assert_eq!(read_request(&mut endless).unwrap_err().status, 431);
        assert!(endless.position() as usize <= MAX_HEAD + 1);
        let many: String = (0..=MAX_PARAMS).map(|i| format!("p{i}=1&")).collect();
        assert_eq!(
            parse(&format!("GET /?{many} HTTP/1.1\r\n\r\n"))
                .unwrap_err()
                .status,
            400
        );
    }

    #[test]
    fn writes_a_response() {
        let mut out = Vec::new();
        Response::error(400, "bad k\nsecond line")
            .write_to(&mut out, false)
            .unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.starts_with("HTTP/1.1 400 Bad Request\r\n"));
        assert!(s.ends_with("\r\n\r\nbad k\n"));
        assert!(s.contains("Content-Length: 6\r\n"));
    }
}
