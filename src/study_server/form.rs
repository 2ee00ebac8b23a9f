//! The few request formats the study server reads, parsed strictly: URL-encoded forms and
//! query strings, and the participant cookie.

/// A decoding failure: the request is malformed (400).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Malformed(pub &'static str);

/// `application/x-www-form-urlencoded` pairs (a body or a query string), decoded: `+` is a
/// space, `%XX` a byte; the result must be UTF-8.
pub fn parse(text: &[u8]) -> Result<Vec<(String, String)>, Malformed> {
    let mut out = Vec::new();
    for pair in text.split(|&b| b == b'&') {
        if pair.is_empty() {
            continue;
        }
        let mut kv = pair.splitn(2, |&b| b == b'=');
        let key = decode(kv.next().unwrap_or_default())?;
        let value = decode(kv.next().unwrap_or_default())?;
        out.push((key, value));
    }
    Ok(out)
}

fn decode(bytes: &[u8]) -> Result<String, Malformed> {
    let hex = |b: u8| match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    };
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' => {
                let h = bytes.get(i + 1).copied().and_then(hex);
                let l = bytes.get(i + 2).copied().and_then(hex);
                match (h, l) {
                    (Some(h), Some(l)) => out.push(h * 16 + l),
                    _ => return Err(Malformed("a bad %-escape")),
                }
                i += 2;
            }
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8(out).map_err(|_| Malformed("not UTF-8"))
}

/// The value of cookie `name` in a `Cookie` header, if present.
pub fn cookie<'a>(header: &'a str, name: &str) -> Option<&'a str> {
    header.split(';').find_map(|part| {
        let (k, v) = part.trim().split_once('=')?;
        (k == name).then_some(v)
    })
}

/// A participant id or token as the server makes them: 32 lower-case hex digits.
pub fn is_id(s: &str) -> bool {
    s.len() == 32 && s.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

pub use crate::common::serving::{random_token as random_id, same_secret};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forms_decode_strictly() {
        assert_eq!(
            parse(b"c0=3&c1=5&x=a+b%21&&empty=").unwrap(),
            vec![
                ("c0".into(), "3".into()),
                ("c1".into(), "5".into()),
                ("x".into(), "a b!".into()),
                ("empty".into(), String::new()),
            ]
        );
        assert!(parse(b"a=%zz").is_err());
        assert!(parse(b"a=%4").is_err());
        assert!(parse(b"a=%ff").is_err());
    }

    #[test]
    fn cookies_ids_and_secrets() {
        let h = "theme=dark; elum_participant=0123456789abcdef0123456789abcdef";
        assert_eq!(
            cookie(h, "elum_participant"),
            Some("0123456789abcdef0123456789abcdef")
        );
        assert_eq!(cookie(h, "other"), None);
        assert!(is_id("0123456789abcdef0123456789abcdef"));
        assert!(!is_id("0123456789ABCDEF0123456789abcdef"));
        assert!(!is_id("../../etc/passwd"));
        let a = random_id().unwrap();
        assert!(is_id(&a));
        assert_ne!(a, random_id().unwrap());
        assert!(same_secret(&a, &a.clone()));
        assert!(!same_secret(&a, "x"));
    }
}
