//! A general Mamdani fuzzy inference engine (FCL and MATLAB .fis I/O).
