//! The little HTTP/1.1 the live view needs: one request a connection, a
//! bounded head and body, `Content-Length` only, the answer and close; and
//! a one-request client. Nothing here opens a file.

use std::io::{self, Read, Write};

/// Longest request line and headers, bytes.
pub const MAX_HEAD: usize = 16 * 1024;
/// Longest request body, bytes (a DETECTOR.toml is a few hundred).
pub const MAX_BODY: usize = 64 * 1024;

/// A request: its method, its path, its query and its body.
#[derive(Debug, PartialEq, Eq)]
pub struct Request {
    /// `GET`, `PUT`, ...
    pub method: String,
    /// The path, without `?query`.
    pub path: String,
    /// The query after `?`, or empty.
    pub query: String,
    /// The body (`Content-Length` bytes).
    pub body: Vec<u8>,
}

/// Why a request was not read; each has its status.
#[derive(Debug)]
pub enum RequestError {
    /// Not an HTTP/1.x request, or a header out of place: 400.
    Malformed(&'static str),
    /// The head is longer than [`MAX_HEAD`]: 431.
    HeadTooLarge,
    /// The body is longer than [`MAX_BODY`]: 413.
    BodyTooLarge(usize),
    /// A body sent chunked, which this server does not read: 411.
    NoLength,
    /// The connection failed or timed out.
    Io(io::Error),
}

impl RequestError {
    /// The status and one-line text to answer with, if the connection
    /// still takes an answer.
    pub fn response(&self) -> Option<(u16, String)> {
        match self {
            Self::Malformed(what) => Some((400, format!("bad request: {what}"))),
            Self::HeadTooLarge => Some((431, format!("request head over {MAX_HEAD} bytes"))),
            Self::BodyTooLarge(length) => Some((
                413,
                format!("request body of {length} bytes, over the {MAX_BODY}-byte limit"),
            )),
            Self::NoLength => Some((411, "a body needs Content-Length".to_owned())),
            Self::Io(_) => None,
        }
    }
}

/// Reads one request from `stream` (which should have a read timeout).
pub fn read_request(stream: &mut impl Read) -> Result<Request, RequestError> {
    let mut head = Vec::with_capacity(1024);
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        if head.len() >= MAX_HEAD {
            return Err(RequestError::HeadTooLarge);
        }
        match stream.read(&mut byte).map_err(RequestError::Io)? {
            0 => return Err(RequestError::Malformed("the connection closed mid-head")),
            _ => head.push(byte[0]),
        }
    }
    let head = std::str::from_utf8(&head).map_err(|_| RequestError::Malformed("not UTF-8"))?;
    let mut lines = head.split("\r\n");
    let request_line = lines.next().unwrap_or_default();
    let mut parts = request_line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(RequestError::Malformed(
            "the request line is not METHOD TARGET VERSION",
        ));
    };
    if !version.starts_with("HTTP/1.") {
        return Err(RequestError::Malformed("not HTTP/1.x"));
    }
    let mut length = 0usize;
    for line in lines.filter(|line| !line.is_empty()) {
        let Some((name, value)) = line.split_once(':') else {
            return Err(RequestError::Malformed("a header without a colon"));
        };
        let value = value.trim();
        if name.eq_ignore_ascii_case("content-length") {
            length = value
                .parse()
                .map_err(|_| RequestError::Malformed("Content-Length is not a number"))?;
        } else if name.eq_ignore_ascii_case("transfer-encoding") {
            return Err(RequestError::NoLength);
        }
    }
    if length > MAX_BODY {
        return Err(RequestError::BodyTooLarge(length));
    }
    let mut body = vec![0u8; length];
    stream.read_exact(&mut body).map_err(RequestError::Io)?;
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    Ok(Request {
        method: method.to_owned(),
        path: path.to_owned(),
        query: query.to_owned(),
        body,
    })
}

/// The reason phrase of the statuses the view answers with.
fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        404 => "Not Found",
        405 => "Method Not Allowed",
        411 => "Length Required",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

/// Writes a whole response and its body; the connection closes after it.
pub fn respond(
    stream: &mut impl Write,
    status: u16,
    content_type: &str,
    body: &[u8],
) -> io::Result<()> {
    write!(
        stream,
        "HTTP/1.1 {status} {}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nConnection: close\r\n\r\n",
        reason(status),
        body.len()
    )?;
    stream.write_all(body)?;
    stream.flush()
}

/// One request to `address` and its answer: the status, the content type
/// and the body. The view's tests ask it this way, and so can a script.
pub fn request(
    address: impl std::net::ToSocketAddrs,
    method: &str,
    path: &str,
    body: &[u8],
) -> io::Result<(u16, String, Vec<u8>)> {
    let mut stream = std::net::TcpStream::connect(address)?;
    stream.set_read_timeout(Some(std::time::Duration::from_secs(30)))?;
    write!(
        stream,
        "{method} {path} HTTP/1.1\r\nHost: pitchvision\r\nContent-Length: {}\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body)?;
    let mut answer = Vec::new();
    stream.read_to_end(&mut answer)?;
    let malformed = || io::Error::new(io::ErrorKind::InvalidData, "not an HTTP answer");
    let end = answer
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .ok_or_else(malformed)?;
    let head = std::str::from_utf8(&answer[..end]).map_err(|_| malformed())?;
    let status = head
        .get(9..12)
        .and_then(|code| code.parse().ok())
        .ok_or_else(malformed)?;
    let content_type = head
        .lines()
        .find_map(|line| line.strip_prefix("Content-Type: "))
        .unwrap_or_default()
        .to_owned();
    Ok((status, content_type, answer[end + 4..].to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &[u8]) -> Result<Request, RequestError> {
        read_request(&mut &text[..])
    }

    #[test]
    fn a_request_with_a_body_and_a_query() {
        let request =
            read(b"PUT /api/config?x=1 HTTP/1.1\r\nHost: a\r\nContent-Length: 4\r\n\r\nab=1")
                .unwrap();
        assert_eq!(
            request,
            Request {
                method: "PUT".into(),
                path: "/api/config".into(),
                query: "x=1".into(),
                body: b"ab=1".to_vec(),
            }
        );
    }

    #[test]
    fn bounds_and_malformed_requests_have_their_statuses() {
        let status = |text: &[u8]| read(text).unwrap_err().response().map(|(s, _)| s);
        let huge = format!("PUT / HTTP/1.1\r\nContent-Length: {}\r\n\r\n", MAX_BODY + 1);
        assert_eq!(status(huge.as_bytes()), Some(413));
        let mut long = b"GET / HTTP/1.1\r\nX: ".to_vec();
        long.resize(MAX_HEAD + 10, b'a');
        assert_eq!(status(&long), Some(431));
        assert_eq!(
            status(b"PUT / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n"),
            Some(411)
        );
        assert_eq!(status(b"GET /\r\n\r\n"), Some(400));
        assert_eq!(status(b"GET / SPDY/3\r\n\r\n"), Some(400));
        assert_eq!(
            status(b"GET / HTTP/1.1\r\nContent-Length: x\r\n\r\n"),
            Some(400)
        );
        assert_eq!(status(b"GET / HTTP/1.1\r\n"), Some(400));
        // A body shorter than its length: the connection failed.
        assert!(matches!(
            read(b"PUT / HTTP/1.1\r\nContent-Length: 9\r\n\r\nab"),
            Err(RequestError::Io(_))
        ));
    }
}
