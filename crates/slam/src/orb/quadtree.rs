//! ORB-SLAM's quadtree keypoint distribution (Mur-Artal et al. 2015, §III-A; ORB-SLAM2's
//! `DistributeOctTree`): the detection area is split recursively into quadrants until there are
//! as many non-empty nodes as features wanted, and each node keeps its strongest corner. This
//! spreads features over the whole image instead of clustering them on the most textured part.

/// A FAST corner candidate on one pyramid level (level coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub x: f32,
    pub y: f32,
    pub response: f32,
}

struct Node {
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
    points: Vec<Candidate>,
}

impl Node {
    fn splittable(&self) -> bool {
        self.points.len() > 1 && (self.x1 - self.x0) > 1.0 && (self.y1 - self.y0) > 1.0
    }

    fn split(self) -> impl Iterator<Item = Node> {
        let xm = 0.5 * (self.x0 + self.x1);
        let ym = 0.5 * (self.y0 + self.y1);
        let mut kids = [
            Node { x0: self.x0, y0: self.y0, x1: xm, y1: ym, points: Vec::new() },
            Node { x0: xm, y0: self.y0, x1: self.x1, y1: ym, points: Vec::new() },
            Node { x0: self.x0, y0: ym, x1: xm, y1: self.y1, points: Vec::new() },
            Node { x0: xm, y0: ym, x1: self.x1, y1: self.y1, points: Vec::new() },
        ];
        for p in self.points {
            let k = usize::from(p.x >= xm) + 2 * usize::from(p.y >= ym);
            kids[k].points.push(p);
        }
        kids.into_iter().filter(|n| !n.points.is_empty())
    }
}

/// Keeps about `target` of `points`, one per quadtree node, the highest response in each.
/// `[x0, x1) × [y0, y1)` is the area the candidates were detected in.
pub fn distribute(
    points: Vec<Candidate>,
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
    target: usize,
) -> Vec<Candidate> {
    if points.is_empty() || target == 0 {
        return Vec::new();
    }
    // Initial nodes: as many square-ish columns as the aspect ratio asks for.
    let n_init = (((x1 - x0) / (y1 - y0).max(1.0)).round() as usize).max(1);
    let hx = (x1 - x0) / n_init as f32;
    let mut nodes: Vec<Node> = (0..n_init)
        .map(|i| Node { x0: x0 + hx * i as f32, y0, x1: x0 + hx * (i + 1) as f32, y1, points: Vec::new() })
        .collect();
    for p in points {
        let i = (((p.x - x0) / hx) as usize).min(n_init - 1);
        nodes[i].points.push(p);
    }
    nodes.retain(|n| !n.points.is_empty());

    while nodes.len() < target {
        let expandable = nodes.iter().filter(|n| n.splittable()).count();
        if expandable == 0 {
            break;
        }
        if nodes.len() + 3 * expandable < target {
            // Splitting every node still leaves us short: split them all.
            let old = std::mem::take(&mut nodes);
            for n in old {
                if n.splittable() { nodes.extend(n.split()) } else { nodes.push(n) }
            }
        } else {
            // Close to the target: split the most populated nodes first, then stop.
            nodes.sort_by_key(|n| std::cmp::Reverse(n.points.len()));
            let total = nodes.len();
            let mut out = Vec::with_capacity(target + 3);
            for (i, n) in nodes.into_iter().enumerate() {
                let remaining = total - i - 1;
                if out.len() + 1 + remaining < target && n.splittable() {
                    out.extend(n.split());
                } else {
                    out.push(n);
                }
            }
            nodes = out;
            break;
        }
    }
    nodes
        .into_iter()
        .filter_map(|n| n.points.into_iter().max_by(|a, b| a.response.total_cmp(&b.response)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_over_the_area_and_keeps_the_strongest() {
        // A dense strong cluster in one corner and sparse weak points elsewhere.
        let mut pts = Vec::new();
        for i in 0..400 {
            pts.push(Candidate { x: (i % 20) as f32, y: (i / 20) as f32, response: 100.0 });
        }
        for i in 0..8 {
            pts.push(Candidate { x: 100.0 + 30.0 * i as f32, y: 150.0, response: 1.0 });
        }
        let kept = distribute(pts, 0.0, 0.0, 320.0, 240.0, 40);
        assert!(kept.len() >= 30 && kept.len() <= 48, "{}", kept.len());
        let far = kept.iter().filter(|p| p.x >= 100.0).count();
        assert_eq!(far, 8, "every isolated point is its own node");
    }

    #[test]
    fn never_more_nodes_than_points() {
        let pts: Vec<Candidate> =
            (0..5).map(|i| Candidate { x: 10.0 * i as f32, y: 5.0, response: i as f32 }).collect();
        assert_eq!(distribute(pts, 0.0, 0.0, 64.0, 48.0, 100).len(), 5);
        assert!(distribute(Vec::new(), 0.0, 0.0, 64.0, 48.0, 100).is_empty());
    }
}
