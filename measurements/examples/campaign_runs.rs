//! Prints each run of a campaign manifest as `id<TAB>data<TAB>scenario<TAB>--set ...` (one
//! line per run, paths resolved), e.g. to simulate the runs with `flutterlab run`:
//! `cargo run -p measurements --example campaign_runs campaigns/example/campaign.ron`.

use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: campaign_runs CAMPAIGN.ron");
        return ExitCode::from(2);
    };
    match measurements::LoadedCampaign::load(path) {
        Ok(c) => {
            for run in c.runs() {
                let sets: Vec<String> = c
                    .overrides(run)
                    .iter()
                    .map(|s| format!("--set\t{s}"))
                    .collect();
                println!(
                    "{}\t{}\t{}\t{}",
                    run.id,
                    c.data_path(run).display(),
                    c.scenario_path(run).display(),
                    sets.join("\t")
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
