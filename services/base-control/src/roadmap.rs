//! Wall map, roadmap and Algorithm 2 (see the crate doc).

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use nalgebra::{Isometry2, Point2};
use parry2d_f64::query;
use parry2d_f64::shape::{Capsule, Polyline};

/// Walls as line segments (the thesis's "line vector map", Fig. 6.9).
#[derive(Debug, Clone)]
pub struct WallMap {
    /// `None` when there are no walls at all.
    shape: Option<Polyline>,
}

impl WallMap {
    /// Walls from their end points.
    pub fn new(walls: &[(Point2<f64>, Point2<f64>)]) -> Self {
        if walls.is_empty() {
            return Self { shape: None };
        }
        let mut vertices = Vec::with_capacity(walls.len() * 2);
        let mut indices = Vec::with_capacity(walls.len());
        for (a, b) in walls {
            let i = u32::try_from(vertices.len()).expect("fewer than 2^32 wall ends");
            vertices.push(*a);
            vertices.push(*b);
            indices.push([i, i + 1]);
        }
        Self {
            shape: Some(Polyline::new(vertices, Some(indices))),
        }
    }

    /// True when a disc of `clearance` radius moved from `a` to `b` touches no wall.
    pub fn free(&self, a: &Point2<f64>, b: &Point2<f64>, clearance: f64) -> bool {
        let Some(walls) = &self.shape else {
            return true;
        };
        let sweep = Capsule::new(*a, *b, clearance);
        let id = Isometry2::identity();
        // Polyline against capsule is a supported pair; an unsupported one would be a bug here.
        !query::intersection_test(&id, walls, &id, &sweep).expect("polyline-capsule test")
    }
}

/// Nodes and undirected edges of the roadmap (edge length is the distance between its nodes).
#[derive(Debug, Clone, Default)]
pub struct Roadmap {
    pub nodes: Vec<Point2<f64>>,
    pub edges: Vec<(usize, usize)>,
}

/// A planned path: the points to drive through, start and end included, and its length.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub points: Vec<Point2<f64>>,
    pub length: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("roadmap edge {edge} joins node {node}, but there are only {nodes} nodes")]
    EdgeNode {
        edge: usize,
        node: usize,
        nodes: usize,
    },
    #[error("no roadmap node can be reached in a straight line from ({x:.2}, {y:.2})")]
    NoNodeFrom { x: f64, y: f64 },
    #[error("no roadmap node sees ({x:.2}, {y:.2}) in a straight line")]
    NoNodeTo { x: f64, y: f64 },
    #[error("the roadmap does not connect ({0:.2}, {1:.2}) with ({2:.2}, {3:.2})")]
    Disconnected(f64, f64, f64, f64),
}

/// Algorithm 2 over one wall map and roadmap, for a robot of `clearance` radius.
#[derive(Debug)]
pub struct Planner {
    walls: WallMap,
    nodes: Vec<Point2<f64>>,
    /// Adjacency: (neighbour, length).
    adjacent: Vec<Vec<(usize, f64)>>,
    clearance: f64,
    /// Closest node with a free line, per target (keyed by its coordinates' bits).
    seen_by: HashMap<(u64, u64), Option<usize>>,
}

/// Dijkstra's queue entry, smallest distance first.
#[derive(PartialEq)]
struct Entry(f64, usize);
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Planner {
    /// Checks the roadmap's edges name existing nodes. Edges are taken as given (the map's author
    /// drew them through free space), not checked against the walls.
    pub fn new(walls: WallMap, roadmap: Roadmap, clearance: f64) -> Result<Self, PlanError> {
        let n = roadmap.nodes.len();
        let mut adjacent = vec![Vec::new(); n];
        for (edge, &(a, b)) in roadmap.edges.iter().enumerate() {
            if let Some(&node) = [a, b].iter().find(|&&i| i >= n) {
                return Err(PlanError::EdgeNode {
                    edge,
                    node,
                    nodes: n,
                });
            }
            let d = nalgebra::distance(&roadmap.nodes[a], &roadmap.nodes[b]);
            adjacent[a].push((b, d));
            adjacent[b].push((a, d));
        }
        Ok(Self {
            walls,
            nodes: roadmap.nodes,
            adjacent,
            clearance,
            seen_by: HashMap::new(),
        })
    }

    pub fn walls(&self) -> &WallMap {
        &self.walls
    }

    /// Steps 2–3: the node closest to `p` with a free straight line to it.
    fn closest_visible(&self, p: &Point2<f64>) -> Option<usize> {
        let mut order: Vec<(f64, usize)> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, q)| (nalgebra::distance_squared(p, q), i))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        order
            .into_iter()
            .map(|(_, i)| i)
            .find(|&i| self.walls.free(p, &self.nodes[i], self.clearance))
    }

    fn closest_visible_cached(&mut self, p: &Point2<f64>) -> Option<usize> {
        let key = (p.x.to_bits(), p.y.to_bits());
        if let Some(hit) = self.seen_by.get(&key) {
            return *hit;
        }
        let found = self.closest_visible(p);
        self.seen_by.insert(key, found);
        found
    }

    /// Step 4: distances and predecessors from `source` over the roadmap.
    fn dijkstra(&self, source: usize) -> (Vec<f64>, Vec<usize>) {
        let n = self.nodes.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut prev = vec![usize::MAX; n];
        let mut queue = BinaryHeap::new();
        dist[source] = 0.0;
        queue.push(Entry(0.0, source));
        while let Some(Entry(d, u)) = queue.pop() {
            if d > dist[u] {
                continue;
            }
            for &(v, w) in &self.adjacent[u] {
                let nd = d + w;
                if nd < dist[v] {
                    dist[v] = nd;
                    prev[v] = u;
                    queue.push(Entry(nd, v));
                }
            }
        }
        (dist, prev)
    }

    /// Algorithm 2 from `from` to `to`.
    pub fn plan(&mut self, from: Point2<f64>, to: Point2<f64>) -> Result<Path, PlanError> {
        if self.walls.free(&from, &to, self.clearance) {
            return Ok(Path {
                points: vec![from, to],
                length: nalgebra::distance(&from, &to),
            });
        }
        let start = self.closest_visible(&from).ok_or(PlanError::NoNodeFrom {
            x: from.x,
            y: from.y,
        })?;
        let end = self
            .closest_visible_cached(&to)
            .ok_or(PlanError::NoNodeTo { x: to.x, y: to.y })?;
        let (dist, prev) = self.dijkstra(start);
        if !dist[end].is_finite() {
            return Err(PlanError::Disconnected(from.x, from.y, to.x, to.y));
        }
        let mut via = vec![end];
        while let Some(&last) = via.last()
            && last != start
        {
            via.push(prev[last]);
        }
        let mut points = vec![from];
        points.extend(via.iter().rev().map(|&i| self.nodes[i]));
        points.push(to);
        let length = points
            .windows(2)
            .map(|w| nalgebra::distance(&w[0], &w[1]))
            .sum();
        Ok(Path { points, length })
    }

    /// The length of Algorithm 2's path from `from` to each target (`None`: no path), with one
    /// Dijkstra for all of them. Equal to `plan(from, t).length` for every target.
    pub fn lengths(&mut self, from: Point2<f64>, targets: &[Point2<f64>]) -> Vec<Option<f64>> {
        // From the start: the lead-in to its closest visible node and the roadmap distances
        // from there, computed once, when the first target needs the roadmap.
        let mut tree: Option<Option<(f64, Vec<f64>)>> = None;
        let mut out = Vec::with_capacity(targets.len());
        for to in targets {
            if self.walls.free(&from, to, self.clearance) {
                out.push(Some(nalgebra::distance(&from, to)));
                continue;
            }
            let tree = tree.get_or_insert_with(|| {
                self.closest_visible(&from).map(|s| {
                    (
                        nalgebra::distance(&from, &self.nodes[s]),
                        self.dijkstra(s).0,
                    )
                })
            });
            let length = match tree {
                None => None,
                Some((lead, along)) => self.closest_visible_cached(to).and_then(|e| {
                    along[e]
                        .is_finite()
                        .then(|| *lead + along[e] + nalgebra::distance(&self.nodes[e], to))
                }),
            };
            out.push(length);
        }
        out
    }
}
