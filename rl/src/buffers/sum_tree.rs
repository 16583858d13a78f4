//! A sum tree: leaves hold non-negative priorities, each inner node the sum
//! of its children, so that setting a priority and drawing a leaf with
//! probability proportional to it both cost O(log n). A parallel min tree
//! gives the smallest priority (for importance-weight normalisation).

/// Sum and min trees over `capacity` leaves (rounded up to a power of two).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SumTree {
    leaves: usize,
    sum: Vec<f64>,
    min: Vec<f64>,
}

impl SumTree {
    /// A tree of `capacity` zero priorities.
    pub fn new(capacity: usize) -> SumTree {
        let leaves = capacity.max(1).next_power_of_two();
        SumTree {
            leaves,
            sum: vec![0.0; 2 * leaves],
            min: vec![f64::INFINITY; 2 * leaves],
        }
    }

    /// Sets leaf `index` to `priority` (≥ 0) and updates its ancestors.
    pub fn set(&mut self, index: usize, priority: f64) {
        let mut node = index + self.leaves;
        self.sum[node] = priority;
        self.min[node] = priority;
        while node > 1 {
            node /= 2;
            self.sum[node] = self.sum[2 * node] + self.sum[2 * node + 1];
            self.min[node] = self.min[2 * node].min(self.min[2 * node + 1]);
        }
    }

    /// The priority of leaf `index`.
    pub fn get(&self, index: usize) -> f64 {
        self.sum[index + self.leaves]
    }

    /// The sum of all priorities.
    pub fn total(&self) -> f64 {
        self.sum[1]
    }

    /// The smallest priority among the leaves set so far.
    pub fn min(&self) -> f64 {
        self.min[1]
    }

    /// The leaf where the running sum of priorities passes `mass`
    /// (0 ≤ mass < total): leaf i is found for mass in
    /// [Σ_{j<i} p_j, Σ_{j≤i} p_j), so it is drawn with probability p_i / total
    /// when mass is uniform.
    pub fn find(&self, mut mass: f64) -> usize {
        let mut node = 1;
        while node < self.leaves {
            let left = 2 * node;
            if mass < self.sum[left] || self.sum[left + 1] == 0.0 {
                node = left;
            } else {
                mass -= self.sum[left];
                node = left + 1;
            }
        }
        node - self.leaves
    }
}
