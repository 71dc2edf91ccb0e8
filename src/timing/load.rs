//! Thin file layer over the pure parsers: reads `.par` / `.tim` files
//! (gzip-compressed ones too, recognised by their magic bytes) and hands the
//! text to [`super::par`] / [`super::tim`].

use std::io::Read;
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::build::{arrivals_from_pairs, BuildError, TimingSet};
use super::par::{parse_par_with, ParError, ParFile, ParOptions};
use super::tim::{parse_tim, rebase_to_common_epoch, TimError, TimFile};

/// Why files could not be loaded.
#[derive(Debug, Error)]
pub enum LoadError {
    /// The file could not be read (or is not UTF-8 / not valid gzip).
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The `.par` text was refused.
    #[error(transparent)]
    Par(#[from] ParError),
    /// The `.tim` text was refused.
    #[error(transparent)]
    Tim(#[from] TimError),
    /// The pairs do not fit together.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// Reads a whole text file; gunzips it when it starts with the gzip magic.
pub fn read_text(path: &Path) -> Result<String, LoadError> {
    let io = |source| LoadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bytes = std::fs::read(path).map_err(io)?;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut out)
            .map_err(io)?;
        out
    } else {
        bytes
    };
    String::from_utf8(bytes)
        .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

/// Loads a `.par` file strictly (unmodelled components are an error).
pub fn load_par(path: impl AsRef<Path>) -> Result<ParFile, LoadError> {
    load_par_with(path, ParOptions::default())
}

/// Loads a `.par` file with options.
pub fn load_par_with(path: impl AsRef<Path>, opts: ParOptions) -> Result<ParFile, LoadError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    Ok(parse_par_with(&text, &path.display().to_string(), opts)?)
}

/// Loads a FORMAT 1 `.tim` (or `.tim.gz`) file with clock readings relative
/// to the integer MJD `epoch_mjd`.
pub fn load_tim(path: impl AsRef<Path>, epoch_mjd: i64) -> Result<TimFile, LoadError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    Ok(parse_tim(&text, &path.display().to_string(), epoch_mjd)?)
}

/// Loads (par, tim) file pairs, puts every tim on the earliest integer MJD
/// ([`rebase_to_common_epoch`]) and builds the sources and arrivals
/// ([`arrivals_from_pairs`]). Also returns the parsed files.
pub fn load_pairs<P: AsRef<Path>, Q: AsRef<Path>>(
    pairs: &[(P, Q)],
    opts: ParOptions,
) -> Result<(Vec<ParFile>, Vec<TimFile>, TimingSet), LoadError> {
    let mut pars = Vec::with_capacity(pairs.len());
    let mut tims = Vec::with_capacity(pairs.len());
    for (p, t) in pairs {
        pars.push(load_par_with(p, opts)?);
        tims.push(load_tim(t, 0)?);
    }
    rebase_to_common_epoch(&mut tims);
    let set = arrivals_from_pairs(pars.iter().zip(tims.iter()))?;
    Ok((pars, tims, set))
}
