//! The cause of an I/O error in words, for the messages of every stage (the errors, the file
//! writes, the renderer's and the rig's reads).

/// The cause of an I/O error in words, without Rust's "(os error N)" suffix.
pub(crate) fn io_cause(e: &std::io::Error) -> String {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::NotFound => "no such file or directory".to_string(),
        K::PermissionDenied => "permission denied".to_string(),
        K::IsADirectory => "is a directory".to_string(),
        K::NotADirectory => "a parent is not a directory".to_string(),
        K::AlreadyExists => "already exists".to_string(),
        K::StorageFull => "no space left on the device".to_string(),
        K::ReadOnlyFilesystem => "the file system is read-only".to_string(),
        K::InvalidData => "the file is not valid UTF-8 text".to_string(),
        K::UnexpectedEof => "the file ends too early".to_string(),
        _ => {
            let s = e.to_string();
            match s.find(" (os error") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    }
}
