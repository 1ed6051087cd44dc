//! Sparse transition structure: an edge list with successor and predecessor indices, and
//! the paper's hierarchical Bakis topology.

use super::HmmError;

/// Sparse transition probabilities between `n` states.
///
/// Edges are stored once, sorted by source state; `succ` indexes them by source and
/// `pred` by target, so both recursions of forward–backward walk only real edges.
/// Missing edges are structural zeros: they are never stored, so they stay exactly zero.
///
/// # Example
/// ```
/// use sogm_core::hmm::Transitions;
/// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
/// assert_eq!(t.n_edges(), 3);
/// assert_eq!(t.prob(0, 1), 0.1);
/// assert_eq!(t.prob(1, 0), 0.0);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Transitions {
    n: usize,
    from: Vec<usize>,
    to: Vec<usize>,
    prob: Vec<f64>,
    succ_offsets: Vec<usize>,
    pred_offsets: Vec<usize>,
    /// Source and probability of every edge in predecessor order (by target), so that
    /// the forward recursion reads them contiguously.
    pred_from: Vec<usize>,
    pred_prob: Vec<f64>,
}

/// Tolerance on row sums of stochastic matrices.
pub const ROW_SUM_TOLERANCE: f64 = 1e-8;

impl Transitions {
    /// Builds the structure from `(from, to, probability)` edges. Every row must sum to
    /// one; zero-probability edges are kept as edges (they can become non-zero in EM only
    /// if present, so pass only the structure you want).
    ///
    /// # Errors
    /// A state index `>= n`, a duplicate edge, a negative or non-finite probability, or a
    /// row that does not sum to one.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.7), (0, 1, 0.3), (1, 1, 1.0)])?;
    /// assert_eq!((t.n_states(), t.n_edges(), t.prob(0, 1), t.prob(1, 0)), (2, 3, 0.3, 0.0));
    /// assert!(Transitions::from_edges(2, &[(0, 0, 0.5), (1, 1, 1.0)]).is_err()); // row 0
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn from_edges(n: usize, edges: &[(usize, usize, f64)]) -> Result<Self, HmmError> {
        if n == 0 {
            return Err(HmmError::InvalidArgument {
                argument: "n_states",
                expected: "at least one state".into(),
                got: "0".into(),
            });
        }
        let mut sorted: Vec<(usize, usize, f64)> = edges.to_vec();
        for (k, &(i, j, p)) in sorted.iter().enumerate() {
            if i >= n || j >= n {
                return Err(HmmError::InvalidArgument {
                    argument: "edges",
                    expected: format!("state indices below {n}"),
                    got: format!("edge {k}: {i} -> {j}"),
                });
            }
            if !p.is_finite() || p < 0.0 {
                return Err(HmmError::InvalidArgument {
                    argument: "edges",
                    expected: "finite non-negative probabilities".into(),
                    got: format!("edge {k}: {i} -> {j} with {p}"),
                });
            }
        }
        sorted.sort_by_key(|&(i, j, _)| (i, j));
        if let Some(w) = sorted
            .windows(2)
            .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
        {
            return Err(HmmError::InvalidArgument {
                argument: "edges",
                expected: "each edge once".into(),
                got: format!("{} -> {} twice", w[0].0, w[0].1),
            });
        }
        let mut succ_offsets = vec![0usize; n + 1];
        for &(i, _, _) in &sorted {
            succ_offsets[i + 1] += 1;
        }
        for i in 0..n {
            succ_offsets[i + 1] += succ_offsets[i];
        }
        let from: Vec<usize> = sorted.iter().map(|e| e.0).collect();
        let to: Vec<usize> = sorted.iter().map(|e| e.1).collect();
        let prob: Vec<f64> = sorted.iter().map(|e| e.2).collect();
        for row in 0..n {
            let sum: f64 = prob[succ_offsets[row]..succ_offsets[row + 1]].iter().sum();
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return Err(HmmError::NotStochastic {
                    argument: "transitions",
                    row,
                    sum,
                });
            }
        }
        let mut pred_edges: Vec<usize> = (0..to.len()).collect();
        pred_edges.sort_by_key(|&e| (to[e], from[e]));
        let mut pred_offsets = vec![0usize; n + 1];
        for &j in &to {
            pred_offsets[j + 1] += 1;
        }
        for j in 0..n {
            pred_offsets[j + 1] += pred_offsets[j];
        }
        let pred_from = pred_edges.iter().map(|&e| from[e]).collect();
        let pred_prob = pred_edges.iter().map(|&e| prob[e]).collect();
        Ok(Self {
            n,
            from,
            to,
            prob,
            succ_offsets,
            pred_from,
            pred_prob,
            pred_offsets,
        })
    }

    /// The paper's hierarchical topology: `n_classes` left-right Bakis chains of
    /// `n_per_class` states each. Within a chain, state `s` moves to `s, s + 1, …,
    /// s + max_jump` (capped at the chain's last state), with equal probabilities; the
    /// last state stays with probability `1 - exit` and moves to the first state of every
    /// *other* class's chain with `exit / (n_classes - 1)`. State `c * n_per_class + s` is
    /// state `s` of class `c`.
    ///
    /// # Errors
    /// Zero classes or states, `exit` outside `[0, 1)`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::bakis(3, 30, 2, 0.1)?; // self, next, skip-one
    /// assert_eq!(t.n_states(), 90);
    /// assert!((t.prob(0, 2) - 1.0 / 3.0).abs() < 1e-12);
    /// assert!((t.prob(29, 30) - 0.05).abs() < 1e-12); // last of class 0 -> first of class 1
    /// assert_eq!(t.prob(29, 0), 0.0);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn bakis(
        n_classes: usize,
        n_per_class: usize,
        max_jump: usize,
        exit: f64,
    ) -> Result<Self, HmmError> {
        if n_classes == 0 || n_per_class == 0 {
            return Err(HmmError::InvalidArgument {
                argument: "n_classes/n_states",
                expected: "at least one class of at least one state".into(),
                got: format!("{n_classes} classes of {n_per_class} states"),
            });
        }
        if !(0.0..1.0).contains(&exit) || (n_classes == 1 && exit != 0.0) {
            return Err(HmmError::InvalidArgument {
                argument: "exit",
                expected: "0 <= exit < 1 (and 0 with a single class)".into(),
                got: format!("{exit}"),
            });
        }
        let mut edges = Vec::new();
        for c in 0..n_classes {
            let base = c * n_per_class;
            for s in 0..n_per_class {
                if s + 1 < n_per_class {
                    let last = (s + max_jump).min(n_per_class - 1);
                    let p = 1.0 / (last - s + 1) as f64;
                    for t in s..=last {
                        edges.push((base + s, base + t, p));
                    }
                } else {
                    edges.push((base + s, base + s, 1.0 - exit));
                    if n_classes > 1 && exit > 0.0 {
                        for other in (0..n_classes).filter(|&o| o != c) {
                            edges.push((
                                base + s,
                                other * n_per_class,
                                exit / (n_classes - 1) as f64,
                            ));
                        }
                    }
                }
            }
        }
        Self::from_edges(n_classes * n_per_class, &edges)
    }

    /// Number of states.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// assert_eq!(Transitions::bakis(3, 10, 2, 0.1)?.n_states(), 30);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn n_states(&self) -> usize {
        self.n
    }

    /// Number of stored edges.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// // one chain of 4 states, self, next and skip-one: 3 + 3 + 2 + 1 edges, not 16
    /// assert_eq!(Transitions::bakis(1, 4, 2, 0.0)?.n_edges(), 9);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn n_edges(&self) -> usize {
        self.prob.len()
    }

    /// Probability of the edge `i -> j` (0 if it is a structural zero).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// assert_eq!((t.prob(0, 1), t.prob(1, 0)), (0.1, 0.0)); // (1, 0) is a structural zero
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn prob(&self, i: usize, j: usize) -> f64 {
        self.successors(i)
            .find(|&(t, _)| t == j)
            .map_or(0.0, |(_, p)| p)
    }

    /// `(to, probability)` of the edges leaving `i`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(3, &[(0, 0, 0.5), (0, 2, 0.5), (1, 1, 1.0), (2, 2, 1.0)])?;
    /// assert_eq!(t.successors(0).collect::<Vec<_>>(), [(0, 0.5), (2, 0.5)]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn successors(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        (self.succ_offsets[i]..self.succ_offsets[i + 1]).map(move |e| (self.to[e], self.prob[e]))
    }

    /// `(from, probability)` of the edges entering `j`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(3, &[(0, 0, 0.5), (0, 2, 0.5), (1, 2, 1.0), (2, 2, 1.0)])?;
    /// let mut into_2: Vec<_> = t.predecessors(2).collect();
    /// into_2.sort_by_key(|&(from, _)| from);
    /// assert_eq!(into_2, [(0, 0.5), (1, 1.0), (2, 1.0)]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn predecessors(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.pred_offsets[j]..self.pred_offsets[j + 1];
        self.pred_from[r.clone()]
            .iter()
            .copied()
            .zip(self.pred_prob[r].iter().copied())
    }

    /// Every edge in predecessor order: offsets by target (`n + 1`), sources and
    /// probabilities, so that `offsets[j]..offsets[j + 1]` are the edges entering `j`.
    pub(crate) fn predecessor_layout(&self) -> (&[usize], &[usize], &[f64]) {
        (&self.pred_offsets, &self.pred_from, &self.pred_prob)
    }

    /// The longest predecessor list's length.
    pub(crate) fn widest_predecessor_list(&self) -> usize {
        widest_list(&self.pred_offsets)
    }

    /// The predecessor lists padded to the longest one's length `width`, where that is
    /// between 1 and `max_width`: sources and probabilities `(n, width)` row-major, each
    /// list in its order and then padding edges from the state itself with probability
    /// 0. `None` for longer lists or none at all.
    pub(crate) fn padded_predecessors(
        &self,
        max_width: usize,
    ) -> Option<(usize, Vec<u32>, Vec<f64>)> {
        pad_lists(
            &self.pred_offsets,
            &self.pred_from,
            &self.pred_prob,
            max_width,
        )
    }

    /// The successor lists padded as [`Self::padded_predecessors`] pads the predecessor
    /// lists: targets and probabilities `(n, width)`, each list in edge order, then
    /// padding edges to the state itself with probability 0.
    pub(crate) fn padded_successors(
        &self,
        max_width: usize,
    ) -> Option<(usize, Vec<u32>, Vec<f64>)> {
        pad_lists(&self.succ_offsets, &self.to, &self.prob, max_width)
    }

    /// Sources and probabilities of the edges entering `j`, as two slices.
    #[inline]
    pub(crate) fn predecessor_slices(&self, j: usize) -> (&[usize], &[f64]) {
        let r = self.pred_offsets[j]..self.pred_offsets[j + 1];
        (&self.pred_from[r.clone()], &self.pred_prob[r])
    }

    /// Edge probabilities, in edge order (sorted by source, then target).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(1, 1, 1.0), (0, 1, 0.25), (0, 0, 0.75)])?;
    /// assert_eq!(t.probs(), [0.75, 0.25, 1.0]); // sorted by source, then target
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn probs(&self) -> &[f64] {
        &self.prob
    }

    /// Source and target of every edge, in edge order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(1, 1, 1.0), (0, 1, 0.25), (0, 0, 0.75)])?;
    /// assert_eq!(t.edges().collect::<Vec<_>>(), [(0, 0), (0, 1), (1, 1)]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.from.iter().copied().zip(self.to.iter().copied())
    }

    /// Target state of every edge, in edge order (sorted by source, then target).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 1, 1.0)])?;
    /// assert_eq!(t.targets(), &[0, 1, 1]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn targets(&self) -> &[usize] {
        &self.to
    }

    /// Index range (into [`probs`](Self::probs)) of the edges leaving `i`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.75), (0, 1, 0.25), (1, 1, 1.0)])?;
    /// assert_eq!(t.row(0), 0..2);
    /// assert_eq!(&t.probs()[t.row(1)], &[1.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.succ_offsets[i]..self.succ_offsets[i + 1]
    }

    /// Replaces the edge probabilities (same structure, edge order).
    ///
    /// # Errors
    /// A wrong length, negative or non-finite values, rows that do not sum to one.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let mut t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 1, 1.0)])?;
    /// t.set_probs(vec![0.9, 0.1, 1.0])?;
    /// assert_eq!(t.prob(0, 0), 0.9);
    /// // rows must stay distributions; a refused update leaves the structure as it was
    /// assert!(t.set_probs(vec![0.9, 0.2, 1.0]).is_err());
    /// assert_eq!(t.prob(0, 1), 0.1);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn set_probs(&mut self, prob: Vec<f64>) -> Result<(), HmmError> {
        if prob.len() != self.prob.len() {
            return Err(HmmError::LengthMismatch {
                argument: "transitions",
                expected: self.prob.len(),
                got: prob.len(),
            });
        }
        let edges: Vec<(usize, usize, f64)> = self
            .edges()
            .zip(&prob)
            .map(|((i, j), &p)| (i, j, p))
            .collect();
        *self = Self::from_edges(self.n, &edges)?;
        Ok(())
    }

    /// The dense `n x n` matrix (row-major), for inspection and tests.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Transitions;
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.75), (0, 1, 0.25), (1, 1, 1.0)])?;
    /// assert_eq!(t.to_dense(), [0.75, 0.25, 0.0, 1.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn to_dense(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.n * self.n];
        for e in 0..self.prob.len() {
            m[self.from[e] * self.n + self.to[e]] = self.prob[e];
        }
        m
    }
}

/// The longest of the lists delimited by `offsets`.
fn widest_list(offsets: &[usize]) -> usize {
    offsets.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0)
}

/// Lists delimited by `offsets` over `ends` and `probs`, padded to the longest one's
/// length `width` (between 1 and `max_width`) with edges of probability 0 to or from the
/// list's own state.
fn pad_lists(
    offsets: &[usize],
    ends: &[usize],
    probs: &[f64],
    max_width: usize,
) -> Option<(usize, Vec<u32>, Vec<f64>)> {
    let width = widest_list(offsets);
    if width == 0 || width > max_width {
        return None;
    }
    let n = offsets.len() - 1;
    let (mut other, mut prob) = (vec![0u32; n * width], vec![0.0; n * width]);
    for j in 0..n {
        let r = offsets[j]..offsets[j + 1];
        let (e, p) = (&ends[r.clone()], &probs[r]);
        for slot in 0..width {
            let (i, q) = e
                .get(slot)
                .zip(p.get(slot))
                .map_or((j, 0.0), |(&i, &q)| (i, q));
            other[j * width + slot] = i as u32;
            prob[j * width + slot] = q;
        }
    }
    Some((width, other, prob))
}

/// States `start..start + len` of a padded predecessor or successor layout
/// ([`Transitions::padded_predecessors`], [`Transitions::padded_successors`]) whose slot
/// `p` is the state plus `offset[p]`: over a run, each slot reads a contiguous slice.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct OffsetRun {
    /// The first state.
    pub(crate) start: usize,
    /// States in the run.
    pub(crate) len: usize,
    /// The other end of slot `p` is the state plus `offset[p]`.
    pub(crate) offset: [isize; OffsetRun::SLOTS],
}

impl OffsetRun {
    /// The most slots of a padded list that a run describes.
    pub(crate) const SLOTS: usize = 4;

    /// Padded lists (`width <= SLOTS` slots per state) cut into the longest runs of equal
    /// offsets, in state order.
    pub(crate) fn split(other: &[u32], width: usize) -> Vec<Self> {
        let mut runs: Vec<Self> = Vec::new();
        for (j, row) in other.chunks_exact(width).enumerate() {
            let mut offset = [0isize; Self::SLOTS];
            for (o, &i) in offset.iter_mut().zip(row) {
                *o = i as isize - j as isize;
            }
            match runs.last_mut() {
                Some(run) if run.offset == offset => run.len += 1,
                _ => runs.push(Self {
                    start: j,
                    len: 1,
                    offset,
                }),
            }
        }
        runs
    }
}

/// Topologies for the tests of the padded layouts, with the padded width each takes:
/// Bakis chains (three predecessors and successors a state), a ring whose lists wrap
/// around (three), and a dense model of six (unpadded: 0).
#[cfg(test)]
pub(crate) fn layout_test_topologies() -> Vec<(Transitions, usize)> {
    let ring: Vec<(usize, usize, f64)> = (0..9)
        .flat_map(|i| [(i, i, 0.5), (i, (i + 1) % 9, 0.25), (i, (i + 4) % 9, 0.25)])
        .collect();
    let dense: Vec<(usize, usize, f64)> = (0..6)
        .flat_map(|i| (0..6).map(move |j| (i, j, 1.0 / 6.0)))
        .collect();
    vec![
        (Transitions::bakis(3, 7, 2, 0.25).expect("bakis"), 3),
        (Transitions::from_edges(9, &ring).expect("ring"), 3),
        (Transitions::from_edges(6, &dense).expect("dense"), 0),
    ]
}
