//! What the run folder records of the current tick: trajectory.csv, obstacles.csv and
//! vertices.csv rows.

use swarmhunt_shared::geometry::arr;
use swarmhunt_shared::runfolder::{
    ObstacleKind, ObstacleRow, TickRecords, TrajectoryRow, VertexRow,
};

use super::World;
use crate::obstacles::Shape;

impl World {
    /// One trajectory row per UAV for the current state.
    pub fn rows(&self) -> Vec<TrajectoryRow> {
        let n = self.hunters();
        self.uavs
            .iter()
            .enumerate()
            .map(|(i, u)| TrajectoryRow {
                t: self.time_s(),
                tick: self.tick,
                agent: u.name.clone(),
                role: if i == n { "target" } else { "hunter" },
                position: arr(&u.state.position),
                velocity: arr(&u.state.velocity),
                attitude: arr(&u.state.attitude),
                thrust_n: u.state.thrust_n,
                downwash_az: u.downwash_az,
                status: u.status,
            })
            .collect()
    }

    /// The obstacles where they are now, for obstacles.csv.
    pub fn obstacle_rows(&self) -> Vec<ObstacleRow> {
        self.obstacles
            .iter()
            .enumerate()
            .map(|(index, o)| ObstacleRow {
                t: self.time_s(),
                tick: self.tick,
                index,
                kind: match o.shape {
                    Shape::Cylinder { height_m } => ObstacleKind::Cylinder { height_m },
                    Shape::Sphere => ObstacleKind::Sphere,
                },
                position: arr(&o.center),
                radius_m: o.radius_m,
            })
            .collect()
    }

    /// The last capture check's vertices, for vertices.csv: what the report plots, so its
    /// distances are the ones the capture tolerance was applied to.
    pub fn vertex_rows(&self) -> Vec<VertexRow> {
        self.judged
            .iter()
            .map(|j| VertexRow {
                t: self.time_s(),
                tick: self.tick,
                agent: self.uavs[j.agent].name.clone(),
                vertex: arr(&j.vertex),
                distance_m: j.distance_m,
            })
            .collect()
    }

    /// Everything the run folder records of the current tick.
    pub fn records(&self) -> TickRecords {
        TickRecords {
            trajectory: self.rows(),
            obstacles: self.obstacle_rows(),
            vertices: self.vertex_rows(),
        }
    }
}
