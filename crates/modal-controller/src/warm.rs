//! Cache warm-up for the next step's EW query, run in the idle part of a cycle
//! ([`crate::Controller::prepare_next`]).

use ew_query::QueryCache;
use nalgebra::Point3;

use crate::Workspaces;

/// Where the next step's EW query is expected, and the query cache the warm-up uses (its own,
/// so that the step's warm start is never touched).
#[derive(Debug, Clone, Default)]
pub(crate) struct NextQuery {
    last_in_device_m: Option<Point3<f64>>,
    predicted_in_device_m: Option<Point3<f64>>,
    cache: QueryCache,
}

impl NextQuery {
    /// Records the handle position a step queried at; the next one is predicted one increment
    /// further (at the same position after the first sample).
    pub(crate) fn observe(&mut self, p_in_device_m: &Point3<f64>) {
        let last = self.last_in_device_m.unwrap_or(*p_in_device_m);
        self.predicted_in_device_m = Some(p_in_device_m + (p_in_device_m - last));
        self.last_in_device_m = Some(*p_in_device_m);
    }

    /// Forgets the positions (a fault or a reset): no warm-up until the next step queries.
    pub(crate) fn forget(&mut self) {
        self.last_in_device_m = None;
        self.predicted_in_device_m = None;
    }

    /// Runs the EW query at the predicted position, which reads the memory (the cell's
    /// candidate list and triangle records) that the next step's query will most likely read.
    /// The answer itself is not needed; the query's cache update keeps the work from being
    /// optimised away. A non-finite prediction or placement is rejected by the query itself.
    pub(crate) fn warm(&mut self, workspaces: &Workspaces<'_>) {
        if let Some(p) = self.predicted_in_device_m {
            let _ = workspaces.translational.query_placed_cached(
                &workspaces.device_from_shoulder,
                &p,
                &mut self.cache,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prediction_is_one_increment_ahead_and_forgotten_on_a_fault() {
        let mut next = NextQuery::default();
        assert_eq!(next.predicted_in_device_m, None);
        next.observe(&Point3::new(0.1, 0.2, 0.3));
        assert_eq!(next.predicted_in_device_m, Some(Point3::new(0.1, 0.2, 0.3)));
        next.observe(&Point3::new(0.2, 0.2, 0.1));
        let predicted = next.predicted_in_device_m.unwrap_or_else(Point3::origin);
        assert!((predicted - Point3::new(0.3, 0.2, -0.1)).norm() < 1e-15);
        next.forget();
        assert_eq!(next.predicted_in_device_m, None);
        next.observe(&Point3::new(1.0, 1.0, 1.0));
        assert_eq!(next.predicted_in_device_m, Some(Point3::new(1.0, 1.0, 1.0)));
    }
}
