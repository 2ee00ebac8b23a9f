//! The light document as JSON (`--format json`): the same content as the XML.
