//! The embedded viewer layout, after the paper's Fig. 3: the layers x queries d_t heatmap on the
//! left; the camera frames top right; bottom right, tabs with the per-layer d_t (median and
//! event markers), the 3D scene, descriptors, action and gripper, event lanes and the event log.

use crate::data::{DirectionInfo, RecordingOptions};
use crate::paths;
use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial2DView, Spatial3DView, StateTimelineView, Tabs,
    TensorView, TextDocumentView, TextLogView, TimeSeriesView, Vertical,
};

/// The Fig. 3 layout for a recording with `opts`.
pub fn fig3_blueprint(opts: &RecordingOptions) -> Blueprint {
    let frames: Vec<ContainerLike> = opts
        .cameras
        .iter()
        .map(|c| {
            Spatial2DView::new(c.as_str())
                .with_origin(paths::camera(c))
                .into()
        })
        .collect();
    let dt = TimeSeriesView::new("d_t per layer (median bold) + events")
        .with_origin("/dt")
        .with_contents(["/dt/**"]);
    let world = Spatial3DView::new("3D scene")
        .with_origin("/world")
        .with_contents(["/world/**"]);
    let descriptors = TimeSeriesView::new("descriptors P̂, Ê")
        .with_origin("/descriptors")
        .with_contents(["/descriptors/**"]);
    let action = TimeSeriesView::new("action")
        .with_origin("/action")
        .with_contents(["/action"]);
    let gripper = TimeSeriesView::new("gripper")
        .with_origin("/gripper")
        .with_contents(["/gripper/**"]);
    let lanes = StateTimelineView::new("events")
        .with_origin("/events/lanes")
        .with_contents(["/events/lanes/**"]);
    let log = TextLogView::new("event log")
        .with_origin("/events/log")
        .with_contents(["/events/log"]);
    let note = TextDocumentView::new("about d_t")
        .with_origin("/policy/note")
        .with_contents(["/policy/note"]);
    let mut tabs: Vec<ContainerLike> = Vec::new();
    if opts.direction != DirectionInfo::NoPolicy {
        tabs.push(dt.into());
    }
    tabs.push(world.into());
    if matches!(opts.direction, DirectionInfo::Layers { .. }) {
        tabs.push(descriptors.into());
    }
    tabs.extend([
        action.into(),
        gripper.into(),
        lanes.into(),
        log.into(),
        note.into(),
    ]);
    let mut right_rows: Vec<ContainerLike> = Vec::new();
    if !frames.is_empty() {
        right_rows.push(Horizontal::new(frames).into());
    }
    right_rows.push(Tabs::new(tabs).into());
    let shares: Vec<f32> = if right_rows.len() == 2 {
        vec![1.0, 1.6]
    } else {
        vec![1.0]
    };
    let right = Vertical::new(right_rows).with_row_shares(shares);
    let root: ContainerLike = if opts.direction == DirectionInfo::NoPolicy {
        right.into()
    } else {
        let heat = TensorView::new("d_t: layers x queries")
            .with_origin(paths::DT_HEATMAP)
            .with_contents([format!("/{}", paths::DT_HEATMAP)]);
        Horizontal::new([heat.into(), right.into()])
            .with_column_shares(vec![1.0, 1.4])
            .into()
    };
    Blueprint::new(root)
        .with_auto_layout(false)
        .with_auto_views(false)
}
