//! What a file holds, told by its first bytes: light XML, light JSON, or something else
//! (an image, a video, a binary), so that [`super::from_slice`] can say which.

/// What the first bytes of a file say it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Nothing but whitespace (or nothing).
    Empty,
    /// UTF-16 text (a UTF-16 byte-order mark).
    Utf16,
    /// Starts with `<` after an optional UTF-8 BOM and whitespace: light XML.
    Xml,
    /// Starts with `{`: light JSON.
    Json,
    /// A known non-document format, or binary data; the label reads "a JPEG image", ...
    Other(&'static str),
    /// UTF-8 text that is neither XML nor JSON.
    Text,
}

/// The UTF-8 byte-order mark.
pub(crate) const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Size of an MPEG transport stream packet: every packet starts with the sync byte 0x47.
const TS_PACKET: usize = 188;

/// Bytes looked at for control characters when telling text from binary data.
const TEXT_PROBE: usize = 1024;

/// The file's kind by content: documents by their first non-whitespace byte (after a UTF-8
/// BOM), everything else by magic bytes (never by file name).
pub(crate) fn kind(bytes: &[u8]) -> Kind {
    if bytes.starts_with(b"\xFF\xFE") || bytes.starts_with(b"\xFE\xFF") {
        return Kind::Utf16;
    }
    let body = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    match body.iter().find(|b| !b.is_ascii_whitespace()) {
        None => return Kind::Empty,
        Some(b'<') => return Kind::Xml,
        Some(b'{') => return Kind::Json,
        Some(_) => {}
    }
    if let Some(label) = magic(bytes) {
        return Kind::Other(label);
    }
    if looks_binary(bytes) {
        Kind::Other("a binary file")
    } else {
        Kind::Text
    }
}

/// The format a file's magic bytes name, if it is one a user may hand over by mistake: the
/// stills and clips `elum analyze` reads.
fn magic(b: &[u8]) -> Option<&'static str> {
    let at = |offset: usize, magic: &[u8]| b.get(offset..).is_some_and(|t| t.starts_with(magic));
    if at(0, b"\xFF\xD8\xFF") {
        return Some("a JPEG image");
    }
    if at(0, b"\x89PNG\r\n\x1A\n") {
        return Some("a PNG image");
    }
    if at(0, b"GIF87a") || at(0, b"GIF89a") {
        return Some("a GIF image");
    }
    if at(0, b"II*\0") || at(0, b"MM\0*") {
        return Some("a TIFF image");
    }
    if at(0, b"RIFF") {
        return Some(if at(8, b"WEBP") {
            "a WebP image"
        } else if at(8, b"AVI ") {
            "an AVI video"
        } else if at(8, b"WAVE") {
            "a WAV audio file"
        } else {
            "a RIFF file"
        });
    }
    if at(4, b"ftyp") {
        // ISO base media: the major brand tells images from movies.
        return Some(match b.get(8..12) {
            Some(b"qt  ") => "a QuickTime movie",
            Some(b"avif" | b"avis") => "an AVIF image",
            Some(b"heic" | b"heix" | b"hevc" | b"heim" | b"heis" | b"mif1" | b"msf1") => {
                "a HEIF image"
            }
            Some(b"M4A " | b"M4B ") => "an MPEG-4 audio file",
            _ => "an MP4 video",
        });
    }
    if at(0, b"\x1A\x45\xDF\xA3") {
        return Some("a Matroska or WebM video");
    }
    // "BM", then the file size and two reserved zero words.
    if at(0, b"BM") && b.get(6..10) == Some(b"\0\0\0\0") {
        return Some("a BMP image");
    }
    // MPEG-TS: the sync byte at the start of two consecutive packets (or of a file that is
    // exactly one packet long).
    if at(0, b"\x47") && (at(TS_PACKET, b"\x47") || b.len() == TS_PACKET) {
        return Some("an MPEG transport stream");
    }
    if at(0, b"\0\0\x01\xBA") {
        return Some("an MPEG program stream");
    }
    None
}

/// Binary data: not UTF-8, or control characters other than tab, newline, form feed and
/// carriage return near the start.
fn looks_binary(bytes: &[u8]) -> bool {
    let probe = &bytes[..bytes.len().min(TEXT_PROBE)];
    let control = probe
        .iter()
        .any(|&b| b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\x0C' | b'\r'));
    control || std::str::from_utf8(bytes).is_err()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `len` bytes starting with `head`, padded with `fill`.
    fn file(head: &[u8], len: usize, fill: u8) -> Vec<u8> {
        let mut v = head.to_vec();
        v.resize(len.max(head.len()), fill);
        v
    }

    #[test]
    fn documents_are_told_by_their_first_byte() {
        assert_eq!(kind(b"<Lighting/>"), Kind::Xml);
        assert_eq!(kind(b" \r\n\t<?xml?>"), Kind::Xml);
        assert_eq!(kind(b"\xEF\xBB\xBF<Lighting/>"), Kind::Xml);
        assert_eq!(kind(b"{\"version\": 1}"), Kind::Json);
        assert_eq!(kind(b"\xEF\xBB\xBF\n {}"), Kind::Json);
        assert_eq!(kind(b""), Kind::Empty);
        assert_eq!(kind(b" \n\t "), Kind::Empty);
        assert_eq!(kind(b"\xEF\xBB\xBF"), Kind::Empty);
        assert_eq!(kind(b"\xFF\xFE<\0"), Kind::Utf16);
        assert_eq!(kind(b"\xFE\xFF\0<"), Kind::Utf16);
        assert_eq!(kind(b"version = 1\n"), Kind::Text);
        // A document is a document even when later bytes look like a magic number.
        assert_eq!(kind(b"<a  ftypqt  />"), Kind::Xml);
        assert_eq!(kind(b"{\"ftyp\": 1}"), Kind::Json);
    }

    #[test]
    fn media_are_told_by_their_magic_bytes() {
        let mut mp4 = file(b"\0\0\0\x20ftypisom", 64, 0);
        assert_eq!(kind(&mp4), Kind::Other("an MP4 video"));
        mp4[8..12].copy_from_slice(b"qt  ");
        assert_eq!(kind(&mp4), Kind::Other("a QuickTime movie"));
        mp4[8..12].copy_from_slice(b"avif");
        assert_eq!(kind(&mp4), Kind::Other("an AVIF image"));
        mp4[8..12].copy_from_slice(b"heic");
        assert_eq!(kind(&mp4), Kind::Other("a HEIF image"));
        for (head, label) in [
            (&b"\xFF\xD8\xFF\xE0\0\x10JFIF"[..], "a JPEG image"),
            (b"\x89PNG\r\n\x1A\n\0\0\0\x0DIHDR", "a PNG image"),
            (b"GIF89a\x01\0\x01\0", "a GIF image"),
            (b"GIF87a\x01\0\x01\0", "a GIF image"),
            (b"II*\0\x08\0\0\0", "a TIFF image"),
            (b"MM\0*\0\0\0\x08", "a TIFF image"),
            (b"RIFF\x24\0\0\0WEBPVP8 ", "a WebP image"),
            (b"RIFF\x24\0\0\0AVI LIST", "an AVI video"),
            (b"RIFF\x24\0\0\0WAVEfmt ", "a WAV audio file"),
            (
                b"\x1A\x45\xDF\xA3\x9F\x42\x86\x81",
                "a Matroska or WebM video",
            ),
            (b"BM\x36\0\x0C\0\0\0\0\0\x36\0", "a BMP image"),
            (b"\0\0\x01\xBA\x44\0\x04", "an MPEG program stream"),
        ] {
            assert_eq!(kind(&file(head, 400, 0)), Kind::Other(label), "{label}");
        }
    }

    #[test]
    fn a_transport_stream_needs_two_sync_bytes_a_packet_apart() {
        let mut ts = file(b"\x47\x40\x00\x10", 2 * TS_PACKET, 0xFF);
        ts[TS_PACKET] = 0x47;
        assert_eq!(kind(&ts), Kind::Other("an MPEG transport stream"));
        assert_eq!(
            kind(&file(b"\x47\x40", TS_PACKET, 0xFF)),
            Kind::Other("an MPEG transport stream")
        );
        // One sync byte and no second packet: binary, not a stream.
        ts[TS_PACKET] = 0x00;
        assert_eq!(kind(&ts), Kind::Other("a binary file"));
        // Text that happens to start with 'G' is text.
        assert_eq!(kind(&file(b"GET /", 400, b'x')), Kind::Text);
        // "BM" text is text; a BMP needs its zero reserved words.
        assert_eq!(kind(b"BMW and Audi\n"), Kind::Text);
    }

    #[test]
    fn binary_data_is_not_text() {
        assert_eq!(kind(b"abc\xC3\x28def"), Kind::Other("a binary file"));
        assert_eq!(kind(b"abc\0def"), Kind::Other("a binary file"));
        assert_eq!(kind(b"caf\xC3\xA9\tlatte\x0C\r\n"), Kind::Text);
    }
}
