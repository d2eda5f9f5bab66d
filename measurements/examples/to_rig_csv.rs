//! Converts a measurement (`.mcap` recording or `.csv` rig table) into a rig table,
//! printing what was repaired: `cargo run -p measurements --example to_rig_csv IN OUT.csv`.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [input, output] = args.as_slice() else {
        eprintln!("usage: to_rig_csv IN.(mcap|csv) OUT.csv");
        return ExitCode::from(2);
    };
    let run = || -> measurements::Result<()> {
        let m = measurements::read(input, &measurements::ReadOptions::default())?;
        measurements::write_rig_csv(output, &m)?;
        println!(
            "{}: {} samples, {:.3} s -> {}; {}",
            input.display(),
            m.len(),
            m.duration_s(),
            output.display(),
            m.repairs
        );
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
