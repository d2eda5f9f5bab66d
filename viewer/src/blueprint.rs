//! The default layout sent at the start of a stream (Rerun blueprint, Rust SDK 0.36).
//!
//! Left: the 3-D deck (¾) above tabs with the event log and the scenario file. Right: heave,
//! pitch and roll; the eight flaps' set-point and angle (a 4 × 2 grid: leading l1..l4 on top,
//! trailing t1..t4 below); motor currents, wind and lasers side by side. The time panel is on
//! the `sim_time` timeline.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial3DView,
    Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

use crate::paths::{self, TIMELINE_TIME};

fn series(name: &str, origin: impl Into<String>) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_origin(origin.into().as_str())
        .into()
}

/// The default layout.
pub fn default_blueprint() -> Blueprint {
    let flaps: Vec<ContainerLike> = (0..recorder::FLAP_NAMES.len())
        .map(|i| {
            series(
                &format!("flap {} (deg)", recorder::FLAP_NAMES[i]),
                paths::plot_flap(i),
            )
        })
        .collect();
    let left = Vertical::new([
        Spatial3DView::new("deck").with_origin(paths::WORLD).into(),
        Tabs::new([
            TextLogView::new("events").with_origin(paths::EVENTS).into(),
            TextDocumentView::new("scenario")
                .with_origin(paths::SCENARIO)
                .into(),
        ])
        .into(),
    ])
    .with_row_shares([3.0, 1.0]);
    let right = Vertical::new([
        series("heave h (mm)", paths::PLOT_H),
        series("pitch α (deg)", paths::PLOT_ALPHA),
        series("roll β (deg)", paths::PLOT_BETA),
        Grid::new(flaps).with_grid_columns(4).into(),
        Horizontal::new([
            series("motor current (A)", paths::PLOT_CURRENT),
            series("wind (m/s)", paths::PLOT_WIND),
            series("lasers (mm)", paths::PLOT_LASERS),
        ])
        .into(),
    ])
    .with_row_shares([1.0, 1.0, 1.0, 2.0, 1.2]);
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([0.45, 0.55]))
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_timeline(TIMELINE_TIME))
}
