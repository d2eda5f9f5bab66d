//! The default layout sent at the start of a stream (Rerun blueprint, Rust SDK 0.36).
//!
//! Top left: the 3-D deck (⅔) above tabs with the event log and the scenario file. Top right:
//! heave, pitch and roll; motor currents, wind and lasers side by side. Below both, across the
//! window's width: the leading flaps l1..l4 beside the trailing flaps t1..t4, each flap's
//! set-point (grey) and angle (its colour): half the window wide, a flap plot labels its time
//! axis every second on a run of a few seconds (a plot per flap, a quarter of the window at
//! most, labelled `+0s` alone). The time panel is on the `sim_time` timeline. The flap plots
//! and the small plots (currents, wind, lasers) have no legend (it would cover the data and
//! be cut off; hovering a line shows its name); heave, pitch and roll have theirs at the top
//! right, clear of the release at the left.
//!
//! The SDK's view builders cannot set a view's legend, so [`Layout`] adds the legend
//! property (`view/<id>/PlotLegend` in the blueprint store) to the blueprint's messages.

use rerun::blueprint::components::{Corner2D, PanelState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::PlotLegend;
use rerun::log::LogMsg;
use rerun::{ApplicationId, EntityPath, RecordingStream, RecordingStreamBuilder};

use crate::error::{Result, ViewerError};
use crate::paths::{self, TIMELINE_TIME};

/// Name of the blueprint timeline the viewer reads layouts on (sequence 0).
const BLUEPRINT_TIMELINE: &str = "blueprint";

/// Entity name of a view's legend property, under the view's blueprint path.
pub const PLOT_LEGEND: &str = "PlotLegend";

/// A blueprint and the legends of some of its time-series views.
pub struct Layout {
    blueprint: Blueprint,
    /// (the view's blueprint path `view/<id>`, its legend).
    pub(crate) legends: Vec<(EntityPath, PlotLegend)>,
}

impl Layout {
    /// `blueprint` with no legend set (each view shows the viewer's default).
    pub(crate) fn new(blueprint: Blueprint) -> Self {
        Self {
            blueprint,
            legends: Vec::new(),
        }
    }

    /// Put the legend of the view at `view` (its blueprint path `view/<id>`, a view of this
    /// layout's blueprint) at its top right.
    pub(crate) fn legend_top_right(&mut self, view: EntityPath) {
        self.legends
            .push((view, PlotLegend::new().with_corner(Corner2D::RightTop)));
    }

    /// The blueprint store's messages (store info, then the data) with the legends, and the
    /// command that activates them, for `application_id`.
    pub fn messages(
        &self,
        application_id: ApplicationId,
        activation: BlueprintActivation,
    ) -> Result<(Vec<LogMsg>, BlueprintActivationCommand)> {
        // The SDK builds the messages under a random blueprint id: capture them.
        let (capture, storage) = RecordingStreamBuilder::new(application_id.clone()).memory()?;
        self.blueprint.send(&capture, activation)?;
        let mut msgs = Vec::new();
        let mut activation_cmd = None;
        for msg in storage.take() {
            match msg {
                LogMsg::BlueprintActivationCommand(cmd) => activation_cmd = Some(cmd),
                msg if msg.store_id().is_blueprint() => msgs.push(msg),
                // The capturing recording's own store info.
                _ => {}
            }
        }
        let cmd = activation_cmd.ok_or(ViewerError::Blueprint(
            "the SDK sent no blueprint activation (is RERUN=off set?)",
        ))?;
        // The legends, in the same blueprint store.
        let (props, prop_storage) = RecordingStreamBuilder::new(application_id)
            .recording_id(cmd.blueprint_id.recording_id().clone())
            .blueprint()
            .memory()?;
        props.set_time_sequence(BLUEPRINT_TIMELINE, 0);
        for (view, legend) in &self.legends {
            props.log(format!("{view}/{PLOT_LEGEND}"), legend)?;
        }
        msgs.extend(
            prop_storage
                .take()
                .into_iter()
                .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
        );
        Ok((msgs, cmd))
    }

    /// Send the layout to `rec` (any sink: file, spawned or connected viewer) and activate it
    /// as [`Blueprint::send`] does.
    pub fn send(&self, rec: &RecordingStream, activation: BlueprintActivation) -> Result<()> {
        let application_id = rec
            .store_info()
            .map(|info| info.application_id().clone())
            .unwrap_or_else(|| ApplicationId::from(crate::APPLICATION_ID));
        let (msgs, cmd) = self.messages(application_id, activation)?;
        rec.send_blueprint(msgs, cmd);
        Ok(())
    }
}

/// The blueprint path of a view (`None` for a container).
pub(crate) fn blueprint_path(view: &ContainerLike) -> Option<EntityPath> {
    match view {
        ContainerLike::View(v) => Some(v.blueprint_path()),
        _ => None,
    }
}

/// The default layout.
pub fn default_layout() -> Layout {
    let hidden = PlotLegend::new().with_visible(false);
    let top_right = PlotLegend::new().with_corner(Corner2D::RightTop);
    let mut legends = Vec::new();
    // A time-series view of the entity `origin` with `legend`.
    let mut plot = |name: &str, origin: &str, legend: &PlotLegend| -> ContainerLike {
        let view = TimeSeriesView::new(name).with_origin(origin).into();
        legends.extend(blueprint_path(&view).map(|p| (p, legend.clone())));
        view
    };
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
    .with_row_shares([2.0, 1.0]);
    let mut right = vec![
        plot("heave h (mm)", paths::PLOT_H, &top_right),
        plot("pitch α (deg)", paths::PLOT_ALPHA, &top_right),
        plot("roll β (deg)", paths::PLOT_BETA, &top_right),
    ];
    right.push(
        Horizontal::new([
            plot("motor current (A)", paths::PLOT_CURRENT, &hidden),
            plot("wind (m/s)", paths::PLOT_WIND, &hidden),
            plot("lasers (mm)", paths::PLOT_LASERS, &hidden),
        ])
        .into(),
    );
    // Heave is the tallest: its legend lists the event markers too.
    let right = Vertical::new(right).with_row_shares([1.5, 1.0, 0.9, 1.2]);
    let top = Horizontal::new([left.into(), right.into()]).with_column_shares([0.45, 0.55]);
    let n = recorder::FLAP_NAMES.len() / 2;
    let mut edge = |name: &str, flaps: std::ops::Range<usize>| -> ContainerLike {
        let view = TimeSeriesView::new(name)
            .with_origin(paths::PLOT_FLAPS)
            .with_contents(flaps.map(|i| format!("+ /{}", paths::plot_flap(i))))
            .into();
        legends.extend(blueprint_path(&view).map(|p| (p, hidden.clone())));
        view
    };
    let flaps = Horizontal::new([
        edge("leading flaps l1–l4 (deg)", 0..n),
        edge("trailing flaps t1–t4 (deg)", n..2 * n),
    ]);
    let blueprint =
        Blueprint::new(Vertical::new([top.into(), flaps.into()]).with_row_shares([0.66, 0.34]))
            .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
            .with_time_panel(TimePanel::new().with_timeline(TIMELINE_TIME));
    Layout { blueprint, legends }
}

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, BTreeSet};

    use rerun::blueprint::components::ContainerKind;
    use rerun::external::re_sdk_types::blueprint::archetypes::{
        ContainerBlueprint, ViewBlueprint, ViewContents,
    };
    use rerun::log::Chunk;

    use super::*;

    /// What the default layout's blueprint messages say, by entity (paths without the
    /// leading `/`).
    #[derive(Default)]
    struct Tables {
        /// View path → its origin.
        origins: BTreeMap<String, String>,
        /// View path → its legend (visible, corner).
        legends: BTreeMap<String, (Vec<bool>, Vec<Corner2D>)>,
        /// View path → its contents queries.
        queries: BTreeMap<String, Vec<String>>,
        /// Container path → its children.
        contents: BTreeMap<String, Vec<String>>,
        /// Container path → its kind.
        kinds: BTreeMap<String, ContainerKind>,
    }

    /// The default layout's messages, checked to be one blueprint store activated as the
    /// default (the store info first, every legend on the blueprint timeline), as [`Tables`].
    fn default_tables() -> Tables {
        let (msgs, cmd) = default_layout()
            .messages(crate::APPLICATION_ID.into(), BlueprintActivation::default())
            .unwrap();
        assert!(cmd.make_active && cmd.make_default);
        assert!(matches!(msgs.first(), Some(LogMsg::SetStoreInfo(_))));
        let mut t = Tables::default();
        for msg in &msgs {
            assert_eq!(msg.store_id(), &cmd.blueprint_id, "one blueprint store");
            let LogMsg::ArrowMsg(_, arrow) = msg else {
                continue;
            };
            let chunk = Chunk::from_arrow_msg(arrow).unwrap();
            let entity = chunk.entity_path().to_string();
            let entity = entity.trim_start_matches('/').to_string();
            if let Some(view) = entity.strip_suffix(&format!("/{PLOT_LEGEND}")) {
                assert!(
                    chunk
                        .timelines()
                        .keys()
                        .any(|t| t.as_str() == BLUEPRINT_TIMELINE)
                );
                let visible: Vec<bool> = chunk
                    .iter_slices::<bool>(PlotLegend::descriptor_visible().component)
                    .flat_map(|v| v.iter().collect::<Vec<_>>())
                    .collect();
                let corner: Vec<Corner2D> = chunk
                    .iter_component::<Corner2D>(PlotLegend::descriptor_corner().component)
                    .flat_map(|c| c.to_vec())
                    .collect();
                t.legends.insert(view.to_string(), (visible, corner));
                continue;
            }
            let origin = ViewBlueprint::descriptor_space_origin().component;
            for o in chunk.iter_slices::<String>(origin) {
                t.origins
                    .insert(entity.clone(), o[0].trim_start_matches('/').to_string());
            }
            let query = ViewContents::descriptor_query().component;
            for q in chunk.iter_slices::<String>(query) {
                let view = entity.trim_end_matches("/ViewContents").to_string();
                t.queries
                    .insert(view, q.iter().map(ToString::to_string).collect());
            }
            let children = ContainerBlueprint::descriptor_contents().component;
            for c in chunk.iter_slices::<String>(children) {
                let c = c.iter().map(|p| p.trim_start_matches('/').to_string());
                t.contents.insert(entity.clone(), c.collect());
            }
            let kind = ContainerBlueprint::descriptor_container_kind().component;
            for k in chunk.iter_component::<ContainerKind>(kind) {
                t.kinds.insert(entity.clone(), k[0]);
            }
        }
        t
    }

    /// Issue 22: the small plots' legends covered their data and were cut off ("l1–l3 of 8");
    /// the large plots' legends covered the release at the left.
    #[test]
    fn small_plots_hide_their_legend_and_large_ones_put_it_top_right() {
        let Tables {
            origins, legends, ..
        } = default_tables();
        let by_origin: BTreeMap<&str, _> = legends
            .iter()
            .map(|(view, legend)| (origins[view].as_str(), legend))
            .collect();
        let small = [
            paths::PLOT_FLAPS,
            paths::PLOT_CURRENT,
            paths::PLOT_WIND,
            paths::PLOT_LASERS,
        ];
        let large = [paths::PLOT_H, paths::PLOT_ALPHA, paths::PLOT_BETA];
        for (view, legend) in &legends {
            let origin = origins[view].as_str();
            if small.contains(&origin) {
                assert_eq!(legend, &(vec![false], vec![]), "{origin}");
            } else {
                assert_eq!(legend, &(vec![], vec![Corner2D::RightTop]), "{origin}");
            }
        }
        let expected: BTreeSet<&str> = small.into_iter().chain(large).collect();
        assert_eq!(by_origin.keys().copied().collect::<BTreeSet<_>>(), expected);
    }

    /// Issue 22: a plot per flap, a quarter of the window wide at most, labelled its time axis
    /// `+0s` alone. The flaps are two plots now, leading and trailing, side by side below the
    /// top row (deck and events beside heave, pitch, roll and the small plots).
    #[test]
    fn the_flaps_are_two_plots_by_edge_across_the_window() {
        let Tables {
            origins,
            queries,
            contents,
            kinds,
            ..
        } = default_tables();
        let parent_of = |child: &str| -> Option<&str> {
            contents
                .iter()
                .find(|(_, c)| c.iter().any(|x| x == child))
                .map(|(p, _)| p.as_str())
        };
        let flap_views: Vec<&str> = origins
            .iter()
            .filter(|(_, o)| o.as_str() == paths::PLOT_FLAPS)
            .map(|(v, _)| v.as_str())
            .collect();
        assert_eq!(flap_views.len(), 2, "one plot per edge");
        let row = parent_of(flap_views[0]).unwrap();
        assert_eq!(kinds[row], ContainerKind::Horizontal);
        let n = recorder::FLAP_NAMES.len() / 2;
        for (view, edge) in contents[row].iter().zip([0..n, n..2 * n]) {
            let want: Vec<String> = edge
                .map(|i| format!("+ /{}", paths::plot_flap(i)))
                .collect();
            assert_eq!(queries[view.as_str()], want, "{view}");
        }
        let root = parent_of(row).unwrap();
        assert_eq!(
            parent_of(root),
            None,
            "the flaps' row is in the root container"
        );
        assert_eq!(kinds[root], ContainerKind::Vertical);
        assert_eq!(contents[root].len(), 2);
        assert_eq!(contents[root][1], row, "the flaps are the bottom row");
        assert_eq!(kinds[contents[root][0].as_str()], ContainerKind::Horizontal);
    }
}
