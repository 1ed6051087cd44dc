//! The AMiRo mini-robot: size, differential-drive kinematics, and a coverage planner that
//! keeps it on the table and off the objects.

use crate::SimError;
use crate::scene::Scene;

/// The robot's geometry and limits (metres, seconds, radians).
///
/// # Example
/// ```
/// use sogm_sim::amiro::{drive, AmiroParams, Pose};
/// let robot = AmiroParams::default();
/// assert_eq!((robot.diameter, robot.wheel_separation), (0.099, 0.069));
/// // commanded wheel speeds beyond the limits are clamped: one second at most max_speed
/// let p = drive(&robot, Pose { x: 0.0, y: 0.0, yaw: 0.0 }, 1.0, 1.0, 1.0);
/// assert!((p.x - robot.max_speed).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct AmiroParams {
    /// Body diameter: 0.099 m.
    pub diameter: f64,
    /// Distance between the wheels: 0.069 m.
    pub wheel_separation: f64,
    /// Body height: 0.084 m.
    pub height: f64,
    /// Largest forward speed in m/s.
    pub max_speed: f64,
    /// Largest turn rate in rad/s.
    pub max_turn_rate: f64,
    /// Extra distance the planner keeps from edges and objects, in metres.
    pub safety_margin: f64,
}

impl Default for AmiroParams {
    fn default() -> Self {
        Self {
            diameter: 0.099,
            wheel_separation: 0.069,
            height: 0.084,
            max_speed: 0.15,
            max_turn_rate: 2.0,
            safety_margin: 0.04,
        }
    }
}

/// The fastest drive and turn a robot may have, so that one control step stays a small
/// motion: 100 m/s and 1 000 rad/s.
const MAX_SPEED: (f64, f64) = (100.0, 1000.0);

/// The slowest drive and turn a robot may have, so that every path ends: 1 mm/s and
/// 1 mrad/s.
const MIN_SPEED: (f64, f64) = (1e-3, 1e-3);

impl AmiroParams {
    /// Checks the parameters: finite sizes in `(0, 10]` m, a safety margin in `[0, 10]` m,
    /// a speed in `[0.001, 100]` m/s and a turn rate in `[0.001, 1000]` rad/s, so that
    /// the robot moves and every path it follows ends.
    ///
    /// # Errors
    /// [`SimError::InvalidArgument`] naming `robot` with the parameters it got.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::amiro::AmiroParams;
    /// AmiroParams::default().validate()?;
    /// assert!(AmiroParams { max_turn_rate: 0.0, ..Default::default() }.validate().is_err());
    /// assert!(AmiroParams { diameter: f64::NAN, ..Default::default() }.validate().is_err());
    /// # Ok::<(), sogm_sim::SimError>(())
    /// ```
    pub fn validate(&self) -> Result<(), SimError> {
        let size = |v: f64| v > 0.0 && v <= 10.0;
        let checks = [
            (
                "robot.diameter",
                self.diameter,
                size(self.diameter),
                "a size in (0, 10] m".to_string(),
            ),
            (
                "robot.wheel_separation",
                self.wheel_separation,
                size(self.wheel_separation),
                "a size in (0, 10] m".to_string(),
            ),
            (
                "robot.height",
                self.height,
                size(self.height),
                "a size in (0, 10] m".to_string(),
            ),
            (
                "robot.safety_margin",
                self.safety_margin,
                (0.0..=10.0).contains(&self.safety_margin),
                "a margin in [0, 10] m".to_string(),
            ),
            (
                "robot.max_speed",
                self.max_speed,
                (MIN_SPEED.0..=MAX_SPEED.0).contains(&self.max_speed),
                format!("a speed in [{}, {}] m/s", MIN_SPEED.0, MAX_SPEED.0),
            ),
            (
                "robot.max_turn_rate",
                self.max_turn_rate,
                (MIN_SPEED.1..=MAX_SPEED.1).contains(&self.max_turn_rate),
                format!("a turn rate in [{}, {}] rad/s", MIN_SPEED.1, MAX_SPEED.1),
            ),
        ];
        for (argument, value, ok, expected) in checks {
            if !ok {
                return Err(SimError::invalid(argument, expected, value));
            }
        }
        Ok(())
    }
}

/// A planar pose: position `(x, y)` in metres and heading `yaw` in radians.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{drive, AmiroParams, Pose};
/// // turning on the spot: the wheels opposite, the position stays
/// let start = Pose { x: 0.3, y: -0.2, yaw: 0.0 };
/// let p = drive(&AmiroParams::default(), start, -0.01, 0.01, 1.0);
/// assert!((p.x - 0.3).abs() < 1e-12 && (p.y + 0.2).abs() < 1e-12);
/// assert!((p.yaw - 0.02 / 0.069).abs() < 1e-12); // (right - left) / wheel separation
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians (0 along +x).
    pub yaw: f64,
}

/// One differential-drive step: wheel speeds `(left, right)` in m/s for `dt` seconds,
/// clamped to the speed and turn-rate limits.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{drive, AmiroParams, Pose};
/// let p = drive(&AmiroParams::default(), Pose { x: 0.0, y: 0.0, yaw: 0.0 }, 0.1, 0.1, 1.0);
/// assert!((p.x - 0.1).abs() < 1e-12 && p.y == 0.0);
/// ```
pub fn drive(params: &AmiroParams, pose: Pose, left: f64, right: f64, dt: f64) -> Pose {
    let v = (0.5 * (left + right)).clamp(-params.max_speed, params.max_speed);
    let w = ((right - left) / params.wheel_separation)
        .clamp(-params.max_turn_rate, params.max_turn_rate);
    let yaw = pose.yaw + w * dt;
    let mid = pose.yaw + 0.5 * w * dt;
    Pose {
        x: pose.x + v * dt * mid.cos(),
        y: pose.y + v * dt * mid.sin(),
        yaw,
    }
}

/// Distance from point `p` to segment `a`-`b`.
fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a[0] + t * dx - p[0]).powi(2) + (a[1] + t * dy - p[1]).powi(2)).sqrt()
}

/// Whether the robot can drive straight from `a` to `b`: its body stays on the table
/// (with the safety margin from the edge) and off every object's footprint circle.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{segment_is_safe, AmiroParams};
/// use sogm_sim::scene::{Object, Scene, Table};
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let mug = Object::Mug { center: [0.0, 0.0], radius: 0.04, height: 0.1 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![mug] };
/// let robot = AmiroParams::default();
/// assert!(segment_is_safe(&scene, &robot, [-0.3, 0.3], [0.3, 0.3])); // beside the mug
/// assert!(!segment_is_safe(&scene, &robot, [-0.3, 0.0], [0.3, 0.0])); // through it
/// assert!(!segment_is_safe(&scene, &robot, [0.0, 0.3], [0.0, 0.49])); // off the edge
/// ```
pub fn segment_is_safe(scene: &Scene, params: &AmiroParams, a: [f64; 2], b: [f64; 2]) -> bool {
    let r = 0.5 * params.diameter + params.safety_margin;
    if !scene.on_table(a[0], a[1], r) || !scene.on_table(b[0], b[1], r) {
        return false; // the table top is convex: both ends on it keeps the segment on it
    }
    scene
        .objects
        .iter()
        .all(|o| point_segment(o.center(), a, b) >= o.footprint_radius() + r)
}

/// Checks a commanded path (waypoints driven in straight lines).
///
/// # Errors
/// [`SimError::UnsafePath`] naming the first segment that would leave the table or
/// enter an object.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{check_path, AmiroParams};
/// use sogm_sim::scene::{Object, Scene, Table};
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let mug = Object::Mug { center: [0.0, 0.0], radius: 0.04, height: 0.1 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![mug] };
/// let robot = AmiroParams::default();
/// check_path(&scene, &robot, &[[-0.3, 0.3], [0.3, 0.3], [0.3, -0.3]])?;
/// let err = check_path(&scene, &robot, &[[-0.3, 0.3], [0.3, -0.3]]).unwrap_err();
/// assert!(err.to_string().contains("segment 0")); // names the segment that hits the mug
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn check_path(
    scene: &Scene,
    params: &AmiroParams,
    waypoints: &[[f64; 2]],
) -> Result<(), SimError> {
    for (i, w) in waypoints.windows(2).enumerate() {
        if !segment_is_safe(scene, params, w[0], w[1]) {
            return Err(SimError::UnsafePath(format!(
                "segment {i} from {:?} to {:?} would leave the table or hit an object",
                w[0], w[1]
            )));
        }
    }
    if let Some(p) = waypoints.first()
        && waypoints.len() == 1
        && !segment_is_safe(scene, params, *p, *p)
    {
        return Err(SimError::UnsafePath(format!("waypoint {p:?} is not safe")));
    }
    Ok(())
}

/// A boustrophedon coverage path over the table: rows `spacing` apart, each split into
/// the stretches that keep clear of the objects; consecutive stretches are joined by
/// [`connect`] (straight when safe, around the obstacles otherwise), and a stretch that
/// cannot be reached safely is left out. Every segment of the result
/// passes [`check_path`].
///
/// # Errors
/// [`SimError::InvalidArgument`] for a row spacing below 1 mm or not finite;
/// [`SimError::UnsafePath`] when the table is too small for the robot or its objects
/// leave no stretch of it free.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{check_path, coverage_path, AmiroParams};
/// use sogm_sim::scene::{Scene, SceneParams};
/// let scene = Scene::random(5, &SceneParams::default())?;
/// let robot = AmiroParams::default();
/// let path = coverage_path(&scene, &robot, 0.12)?;
/// assert!(path.len() > 4);
/// check_path(&scene, &robot, &path)?; // every segment stays on the table, off the objects
/// assert!(coverage_path(&scene, &robot, 0.0).is_err());
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn coverage_path(
    scene: &Scene,
    params: &AmiroParams,
    spacing: f64,
) -> Result<Vec<[f64; 2]>, SimError> {
    params.validate()?;
    if !(spacing.is_finite() && spacing >= 0.001) {
        return Err(SimError::InvalidArgument {
            argument: "row_spacing",
            expected: "a row spacing of at least 0.001 m".into(),
            got: format!("{spacing}"),
        });
    }
    let t = &scene.table;
    let r = 0.5 * params.diameter + params.safety_margin + 1e-6;
    let (hx, hy) = (0.5 * t.size[0] - r, 0.5 * t.size[1] - r);
    if hx <= 0.0 || hy <= 0.0 {
        return Err(SimError::UnsafePath(
            "the table is too small for the robot".into(),
        ));
    }
    let mut strokes: Vec<([f64; 2], [f64; 2])> = Vec::new();
    let rows = ((2.0 * hy) / spacing).floor() as usize + 1;
    for k in 0..rows {
        let y = t.center[1] - hy + (2.0 * hy) * k as f64 / (rows.max(2) - 1) as f64;
        let mut free = vec![(t.center[0] - hx, t.center[0] + hx)];
        for o in &scene.objects {
            let c = o.center();
            let rad = o.footprint_radius() + r;
            let dy = (y - c[1]).abs();
            if dy >= rad {
                continue;
            }
            let dx = (rad * rad - dy * dy).sqrt();
            let (lo, hi) = (c[0] - dx, c[0] + dx);
            free = free
                .into_iter()
                .flat_map(|(a, b)| {
                    let mut out = Vec::new();
                    if lo > a {
                        out.push((a, lo.min(b)));
                    }
                    if hi < b {
                        out.push((hi.max(a), b));
                    }
                    out
                })
                .filter(|(a, b)| b - a > 1e-3)
                .collect();
        }
        if k % 2 == 1 {
            free.reverse();
            strokes.extend(free.into_iter().map(|(a, b)| ([b, y], [a, y])));
        } else {
            strokes.extend(free.into_iter().map(|(a, b)| ([a, y], [b, y])));
        }
    }
    // Start with the longest stroke (in the table's main free region, not in a pocket
    // between objects and the edge), then take the rows in order from there.
    let longest = strokes
        .iter()
        .enumerate()
        .max_by(|x, y| {
            let len = |s: &([f64; 2], [f64; 2])| (s.1[0] - s.0[0]).abs();
            len(x.1).total_cmp(&len(y.1)).then(y.0.cmp(&x.0))
        })
        .map_or(0, |(i, _)| i);
    strokes.rotate_left(longest);
    let mut path: Vec<[f64; 2]> = Vec::new();
    let mut grid = PlannerGrid::new(scene, params);
    for (a, b) in strokes {
        if !segment_is_safe(scene, params, a, b) {
            continue;
        }
        match path.last().copied() {
            None => path.extend([a, b]),
            Some(last) => {
                if let Some(route) = connect_over(&mut grid, last, a) {
                    path.extend(route);
                    path.push(b);
                }
            }
        }
    }
    if path.is_empty() {
        return Err(SimError::UnsafePath(
            "the objects leave no stretch of the table free for the robot".into(),
        ));
    }
    check_path(scene, params, &path)?;
    Ok(path)
}

/// A safe route from `a` to `b` (excluding `a`, ending at `b`): the straight segment when
/// it is safe, otherwise a breadth-first search over a 2 cm grid of safe points on the
/// table, shortened greedily to the fewest straight, safe segments. `None` when `b`
/// cannot be reached.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{check_path, connect, AmiroParams};
/// use sogm_sim::scene::{Object, Scene, Table};
/// let table = Table { center: [0.0, 0.0], size: [1.0, 1.0], height: 0.7, thickness: 0.03 };
/// let mug = Object::Mug { center: [0.0, 0.0], radius: 0.05, height: 0.1 };
/// let scene = Scene { floor: [2.0, 2.0], walls: false, table, objects: vec![mug] };
/// let robot = AmiroParams::default();
/// let (a, b) = ([-0.3, 0.0], [0.3, 0.0]); // the mug is in the way
/// let route = connect(&scene, &robot, a, b).expect("around the mug");
/// assert!(route.len() >= 2 && route.last() == Some(&b));
/// let mut path = vec![a];
/// path.extend(route);
/// check_path(&scene, &robot, &path)?;
/// assert_eq!(connect(&scene, &robot, a, [-0.3, 0.3]), Some(vec![[-0.3, 0.3]])); // straight
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn connect(
    scene: &Scene,
    params: &AmiroParams,
    a: [f64; 2],
    b: [f64; 2],
) -> Option<Vec<[f64; 2]>> {
    if segment_is_safe(scene, params, a, b) {
        return Some(vec![b]); // straight: no planner grid needed
    }
    detour(&mut PlannerGrid::new(scene, params), a, b)
}

/// The 8 moves from a point of the planner's grid to its neighbours, `(dx, dy)`.
const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// The 2 cm grid of points over the table that [`connect`] searches, remembering which
/// points are safe and which straight moves between neighbouring points are, so that the
/// many detours of one coverage path test each only once (the answers are those of
/// [`segment_is_safe`], bit for bit).
struct PlannerGrid<'a> {
    scene: &'a Scene,
    params: &'a AmiroParams,
    nx: usize,
    ny: usize,
    origin: [f64; 2],
    /// Per point: 0 not tested yet, 1 safe, 2 not safe.
    point: Vec<u8>,
    /// Per point, two bits per move of [`MOVES`]: tested, and safe.
    moves: Vec<u16>,
    /// Per point, the number of the last search that reached it (0: none), so that a
    /// search needs no clearing of an array over the whole table (which cost more than
    /// the search itself on tables of tens of metres); the zeroed pages of a large table
    /// are only touched near the obstacles searched around.
    reached: Vec<u32>,
    /// Per point, where that search came to it from.
    came_from: Vec<u32>,
    /// The number of the current search.
    search: u32,
}

impl<'a> PlannerGrid<'a> {
    const STEP: f64 = 0.02;

    fn new(scene: &'a Scene, params: &'a AmiroParams) -> Self {
        let t = &scene.table;
        let (nx, ny) = (
            (t.size[0] / Self::STEP) as usize + 1,
            (t.size[1] / Self::STEP) as usize + 1,
        );
        Self {
            scene,
            params,
            nx,
            ny,
            origin: [t.center[0] - 0.5 * t.size[0], t.center[1] - 0.5 * t.size[1]],
            point: vec![0; nx * ny],
            moves: vec![0; nx * ny],
            reached: vec![0; nx * ny],
            came_from: vec![0; nx * ny],
            search: 0,
        }
    }

    fn centre(&self, i: usize) -> [f64; 2] {
        [
            self.origin[0] + (i % self.nx) as f64 * Self::STEP,
            self.origin[1] + (i / self.nx) as f64 * Self::STEP,
        ]
    }

    fn cell(&self, p: [f64; 2]) -> usize {
        let ix = (((p[0] - self.origin[0]) / Self::STEP).round() as usize).min(self.nx - 1);
        let iy = (((p[1] - self.origin[1]) / Self::STEP).round() as usize).min(self.ny - 1);
        iy * self.nx + ix
    }

    fn safe(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        segment_is_safe(self.scene, self.params, a, b)
    }

    /// Whether the robot may stand at point `i`.
    fn point_is_free(&mut self, i: usize) -> bool {
        if self.point[i] == 0 {
            let c = self.centre(i);
            self.point[i] = if self.safe(c, c) { 1 } else { 2 };
        }
        self.point[i] == 1
    }

    /// Whether the straight move `m` of [`MOVES`] from point `i` to point `j` is safe.
    fn move_is_safe(&mut self, i: usize, m: usize, j: usize) -> bool {
        let (tested, safe) = (1u16 << (2 * m), 1u16 << (2 * m + 1));
        if self.moves[i] & tested == 0 {
            let ok = self.safe(self.centre(i), self.centre(j));
            self.moves[i] |= tested | if ok { safe } else { 0 };
        }
        self.moves[i] & safe != 0
    }

    /// Whether the current search reached point `i`.
    fn was_reached(&self, i: usize) -> bool {
        self.reached[i] == self.search
    }

    /// Marks point `i` reached by the current search, coming from point `from`.
    fn reach(&mut self, i: usize, from: usize) {
        self.reached[i] = self.search;
        // Point numbers fit: a table of at most 100 m has at most 5 001^2 points.
        self.came_from[i] = from as u32;
    }

    /// The points within two steps of `p`'s nearest point.
    fn near(&self, p: [f64; 2]) -> Vec<usize> {
        let c = self.cell(p) as i64;
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let (cx, cy) = (c % nx, c / nx);
        let mut out = Vec::new();
        for dy in -2..=2 {
            for dx in -2..=2 {
                let (x, y) = (cx + dx, cy + dy);
                if x >= 0 && y >= 0 && x < nx && y < ny {
                    out.push((y * nx + x) as usize);
                }
            }
        }
        out
    }
}

/// [`connect`] over a planner grid shared by the detours of one coverage path.
fn connect_over(grid: &mut PlannerGrid<'_>, a: [f64; 2], b: [f64; 2]) -> Option<Vec<[f64; 2]>> {
    if grid.safe(a, b) {
        return Some(vec![b]);
    }
    detour(grid, a, b)
}

/// The way around from `a` to `b` when the straight line is not safe: a breadth-first
/// search over the planner grid's free points.
fn detour(grid: &mut PlannerGrid<'_>, a: [f64; 2], b: [f64; 2]) -> Option<Vec<[f64; 2]>> {
    // Enter the grid from `a` and leave it to `b` through nearby free points reachable in
    // a straight, safe line (the end points themselves need not be grid points).
    grid.search = grid.search.checked_add(1)?;
    let mut queue = std::collections::VecDeque::new();
    for j in grid.near(a) {
        if grid.point_is_free(j) && grid.safe(a, grid.centre(j)) {
            grid.reach(j, j);
            queue.push_back(j);
        }
    }
    let exits: Vec<usize> = grid
        .near(b)
        .into_iter()
        .filter(|&j| grid.point_is_free(j) && grid.safe(grid.centre(j), b))
        .collect();
    let mut goal = None;
    while let Some(i) = queue.pop_front() {
        if exits.contains(&i) {
            goal = Some(i);
            break;
        }
        let (x, y) = ((i % grid.nx) as i64, (i / grid.nx) as i64);
        for (m, &(dx, dy)) in MOVES.iter().enumerate() {
            let (xx, yy) = (x + dx, y + dy);
            if xx < 0 || yy < 0 || xx >= grid.nx as i64 || yy >= grid.ny as i64 {
                continue;
            }
            let j = yy as usize * grid.nx + xx as usize;
            if !grid.was_reached(j) && grid.point_is_free(j) && grid.move_is_safe(i, m, j) {
                grid.reach(j, i);
                queue.push_back(j);
            }
        }
    }
    let goal = goal?;
    let mut cells = vec![goal];
    loop {
        let c = *cells.last()?;
        let p = grid.came_from[c] as usize;
        if p == c {
            break;
        }
        cells.push(p);
    }
    cells.reverse();
    let mut points: Vec<[f64; 2]> = vec![a];
    points.extend(cells.iter().map(|&c| grid.centre(c)));
    points.push(b);
    // Greedy shortcut: from each point, jump to the farthest point reachable straight.
    let mut route = Vec::new();
    let mut at = 0;
    while at + 1 < points.len() {
        let mut next = at + 1;
        for j in (at + 1..points.len()).rev() {
            if grid.safe(points[at], points[j]) {
                next = j;
                break;
            }
        }
        if !grid.safe(points[at], points[next]) {
            return None;
        }
        route.push(points[next]);
        at = next;
    }
    Some(route)
}

/// Poses at `dt` seconds along waypoints: the robot turns on the spot towards the next
/// waypoint at its turn-rate limit, then drives straight at its speed limit.
///
/// # Errors
/// [`SimError::InvalidArgument`] when `params` fail [`AmiroParams::validate`], `dt` is
/// not a positive finite number of seconds, or a waypoint is not finite or lies beyond
/// [`MAX_REACH`](crate::world::MAX_REACH) of the origin.
///
/// # Example
/// ```
/// use sogm_sim::amiro::{follow, AmiroParams};
/// let robot = AmiroParams::default();
/// // 0.3 m along x at 0.15 m/s, sampled at 10 Hz: about 2 s of poses
/// let poses = follow(&robot, &[[0.0, 0.0], [0.3, 0.0]], 0.1)?;
/// let last = poses.last().unwrap();
/// assert!((last.x - 0.3).abs() < 1e-9 && last.y.abs() < 1e-12);
/// assert!((19..=22).contains(&poses.len()));
/// assert!(follow(&robot, &[[0.0, 0.0], [f64::INFINITY, 0.0]], 0.1).is_err());
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn follow(
    params: &AmiroParams,
    waypoints: &[[f64; 2]],
    dt: f64,
) -> Result<Vec<Pose>, SimError> {
    follow_for(params, waypoints, dt, usize::MAX)
}

/// [`follow`] for at most `max_poses` poses (the first `max_poses` of them): a run that
/// stops after a given duration never computes the rest of the path.
///
/// # Errors
/// As [`follow`].
///
/// # Example
/// ```
/// use sogm_sim::amiro::{follow, follow_for, AmiroParams};
/// let robot = AmiroParams::default();
/// let path = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.3]];
/// let first = follow_for(&robot, &path, 0.1, 5)?;
/// assert_eq!(first, follow(&robot, &path, 0.1)?[..5]);
/// assert!(follow_for(&robot, &path, 0.0, 5).is_err()); // no time passes: no motion
/// # Ok::<(), sogm_sim::SimError>(())
/// ```
pub fn follow_for(
    params: &AmiroParams,
    waypoints: &[[f64; 2]],
    dt: f64,
    max_poses: usize,
) -> Result<Vec<Pose>, SimError> {
    params.validate()?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SimError::InvalidArgument {
            argument: "dt",
            expected: "a positive finite time step in seconds".into(),
            got: format!("{dt}"),
        });
    }
    let reach = crate::world::MAX_REACH;
    if let Some((i, w)) = waypoints
        .iter()
        .enumerate()
        .find(|(_, w)| !w.iter().all(|c| c.abs() <= reach))
    {
        return Err(SimError::InvalidArgument {
            argument: "waypoints",
            expected: format!("finite points with both coordinates within ±{reach} m"),
            got: format!("{w:?} at index {i}"),
        });
    }
    Ok(follow_valid(params, waypoints, dt, max_poses))
}

/// [`follow_for`] on checked arguments.
fn follow_valid(
    params: &AmiroParams,
    waypoints: &[[f64; 2]],
    dt: f64,
    max_poses: usize,
) -> Vec<Pose> {
    let mut poses = Vec::new();
    if max_poses == 0 {
        return poses;
    }
    let Some(first) = waypoints.first() else {
        return poses;
    };
    let mut pose = Pose {
        x: first[0],
        y: first[1],
        yaw: waypoints
            .get(1)
            .map_or(0.0, |b| (b[1] - first[1]).atan2(b[0] - first[0])),
    };
    poses.push(pose);
    if poses.len() >= max_poses {
        return poses;
    }
    for w in waypoints.windows(2) {
        let (b, dx, dy) = (w[1], w[1][0] - pose.x, w[1][1] - pose.y);
        let dist = (dx * dx + dy * dy).sqrt();
        if dist < 1e-9 {
            continue;
        }
        let target = dy.atan2(dx);
        let mut turn = (target - pose.yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        while turn.abs() > 1e-9 {
            let step = turn.clamp(-params.max_turn_rate * dt, params.max_turn_rate * dt);
            pose.yaw += step;
            turn -= step;
            poses.push(pose);
            if poses.len() >= max_poses {
                return poses;
            }
        }
        pose.yaw = target;
        let n = (dist / (params.max_speed * dt)).ceil().max(1.0) as usize;
        let start = (pose.x, pose.y);
        for i in 1..=n {
            let f = i as f64 / n as f64;
            pose.x = start.0 + f * dx;
            pose.y = start.1 + f * dy;
            poses.push(pose);
            if poses.len() >= max_poses {
                return poses;
            }
        }
        pose.x = b[0];
        pose.y = b[1];
    }
    poses
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneParams;

    /// A table crowded with 20 objects, 5 cm apart: many detours.
    fn crowded(seed: u64) -> Scene {
        let p = SceneParams {
            n_objects: 20,
            clearance: 0.05,
            ..SceneParams::default()
        };
        Scene::random(seed, &p).expect("scene")
    }

    #[test]
    fn the_planner_grid_remembers_the_answers_of_the_safety_test() {
        // Every point and every move, asked twice in a scrambled order: the answers of
        // `segment_is_safe` each time.
        let robot = AmiroParams::default();
        let scene = crowded(4);
        let mut grid = PlannerGrid::new(&scene, &robot);
        let n = grid.nx * grid.ny;
        let mut blocked = 0;
        for round in 0..2 {
            for k in 0..n {
                let i = (k * 7919 + round * 31) % n;
                let c = grid.centre(i);
                assert_eq!(grid.point_is_free(i), segment_is_safe(&scene, &robot, c, c));
                let (x, y) = ((i % grid.nx) as i64, (i / grid.nx) as i64);
                for m in (0..MOVES.len()).rev() {
                    let (xx, yy) = (x + MOVES[m].0, y + MOVES[m].1);
                    if xx < 0 || yy < 0 || xx >= grid.nx as i64 || yy >= grid.ny as i64 {
                        continue;
                    }
                    let j = yy as usize * grid.nx + xx as usize;
                    let truth = segment_is_safe(&scene, &robot, c, grid.centre(j));
                    assert_eq!(grid.move_is_safe(i, m, j), truth, "point {i}, move {m}");
                    blocked += usize::from(!truth);
                }
            }
        }
        assert!(blocked > 1000, "only {blocked} unsafe moves");
    }

    #[test]
    fn detours_over_one_shared_planner_grid_are_the_detours_of_fresh_ones() {
        // What a grid remembers from earlier detours never changes a later one.
        let robot = AmiroParams::default();
        let mut detours = 0;
        for seed in 0..3 {
            let scene = crowded(seed);
            let t = &scene.table;
            let mut shared = PlannerGrid::new(&scene, &robot);
            let at = |fx: f64, fy: f64| {
                [
                    t.center[0] + fx * (0.5 * t.size[0] - 0.1),
                    t.center[1] + fy * (0.5 * t.size[1] - 0.1),
                ]
            };
            for k in 0..80 {
                let f = k as f64 / 80.0;
                let a = at((7.0 * f).sin(), (5.0 * f).cos());
                let b = at((3.0 * f + 1.0).cos(), (11.0 * f).sin());
                let fresh = connect(&scene, &robot, a, b);
                assert_eq!(
                    connect_over(&mut shared, a, b),
                    fresh,
                    "seed {seed}, {a:?} -> {b:?}"
                );
                if fresh.as_ref().is_some_and(|r| r.len() > 1) {
                    detours += 1;
                }
            }
        }
        assert!(detours > 10, "only {detours} routes went around objects");
    }
}
