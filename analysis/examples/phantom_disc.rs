//! Writes the synthetic disc of `discdiag_analysis::synthetic::disc` as a
//! Phantom full dump (double precision, one MPI block, through the
//! repository's Phantom writer), for measuring the reader and the split of
//! a dump between MPI ranks on a large file (docs/scaling.md):
//!
//! ```sh
//! cargo run -p discdiag-analysis --example phantom_disc -- 10000000 big_00000
//! ```
//!
//! Arguments: the particle count N and the output path (written
//! atomically); the dump of N particles takes 60 N bytes.

use std::io::BufWriter;
use std::path::Path;
use std::process::ExitCode;

use discdiag_analysis::io::phantom_write::{GFORTRAN_MAX_SUBRECORD, snapshot_dump, write_dump};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [n, out] = args.as_slice() else {
        return Err("usage: phantom_disc N OUT".into());
    };
    let n: usize = n
        .parse()
        .map_err(|_| format!("N = {n:?} is not a particle count"))?;
    let disc = discdiag_analysis::synthetic::disc(n, 1, 0.0)?;
    let spec = snapshot_dump(&disc, &[n], &|_| false, GFORTRAN_MAX_SUBRECORD)?;
    drop(disc);
    let out = Path::new(out);
    discdiag_analysis::io::write_atomic(out, |tmp| {
        let io = |source| discdiag_analysis::Error::Io {
            path: tmp.to_path_buf(),
            source,
        };
        let mut file = BufWriter::new(std::fs::File::create(tmp).map_err(io)?);
        write_dump(&spec, &mut file).map_err(io)?;
        file.into_inner()
            .map_err(|e| io(e.into_error()))?
            .sync_all()
            .map_err(io)
    })?;
    println!("{}: {n} particles", out.display());
    Ok(())
}
