//! Problems with the user's input (flags, config files, the files of `activepose_formats`):
//! the exit code is 2. One type for all of them, the files' own: where (the flag, or the file
//! and a path into it like `cameras[1].R`) and what was wrong.

pub use activepose_formats::FormatError as InputError;
