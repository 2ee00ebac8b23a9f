//! Writing and reading the light XML.
