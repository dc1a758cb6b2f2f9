//! `astron plan SCENARIO [--knowledge K] [--method M] [--lazy] [--max-states N] [--max-nodes N]
//! [--max-edges N] [--json] [--svg OUT] [--dot OUT]`:
//! builds the action graph and prints every strategy's cost and the best action sequence.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::ValueEnum;
use planner::action_graph::ActionGraphParams;
use planner::methods::{self, Method};

use super::plan_report::PlanReport;
use super::Outcome;

/// Command-line options of `astron plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Scenario file (JSON, DESIGN.md §4).
    pub scenario: PathBuf,
    /// Knowledge: `astron`, `wdag`, or a knowledge file; overrides the scenario's choice.
    #[arg(long)]
    pub knowledge: Option<String>,
    /// Planning method.
    #[arg(long, value_enum, default_value_t = MethodArg::ActionGraph)]
    pub method: MethodArg,
    /// Print the JSON report instead of text.
    #[arg(long)]
    pub json: bool,
    /// Build layers only as the search reaches them (action graph; the same plan as without,
    /// reporting only the strategies the search found: those that compete for the best).
    #[arg(long)]
    pub lazy: bool,
    /// Most world states to build before giving up.
    #[arg(long, value_name = "N", default_value_t = 4096)]
    pub max_states: usize,
    /// Work budget: most nodes over all layers before giving up (memory and build time grow
    /// with them).
    #[arg(long, value_name = "N", default_value_t = planner::action_graph::DEFAULT_MAX_NODES)]
    pub max_nodes: usize,
    /// Work budget: most edges over all layers before giving up.
    #[arg(long, value_name = "N", default_value_t = planner::action_graph::DEFAULT_MAX_EDGES)]
    pub max_edges: usize,
    /// Also draw the map, the layers, every strategy and the plan to this SVG file.
    #[arg(long, value_name = "OUT")]
    pub svg: Option<PathBuf>,
    /// Also write the action graph (one cluster per layer, action edges labelled) as Graphviz
    /// to this file (`dot -Tsvg OUT`).
    #[arg(long, value_name = "OUT")]
    pub dot: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// The multi-layer action graph.
    ActionGraph,
    /// One layer; interactable objects passable at their action's cost.
    PriorOnly,
    /// One layer; objects actions would clear already gone, no actions.
    PosteriorOnly,
    /// Fewest actions first, each checked on the motion of its state.
    Tamp,
    /// Navigation among movable obstacles.
    Namo,
}

impl From<MethodArg> for Method {
    fn from(method: MethodArg) -> Self {
        match method {
            MethodArg::ActionGraph => Method::ActionGraph,
            MethodArg::PriorOnly => Method::PriorOnly,
            MethodArg::PosteriorOnly => Method::PosteriorOnly,
            MethodArg::Tamp => Method::Tamp,
            MethodArg::Namo => Method::Namo,
        }
    }
}

/// Builds the action graph, prints the report, draws it if asked.
pub fn run(args: &PlanArgs) -> anyhow::Result<Outcome> {
    let world = planner::scenario::load_scenario(&args.scenario)?;
    if world.task.is_empty() {
        anyhow::bail!(
            "{}: task: missing; `astron plan` needs a goal or a goal_scene (only `astron run` takes \
             its tasks from task/request)",
            args.scenario.display()
        );
    }
    let knowledge = super::resolve_knowledge(&world, args.knowledge.as_deref())?;
    let method = Method::from(args.method);

    let started = Instant::now();
    let params = ActionGraphParams {
        lazy: args.lazy,
        max_states: args.max_states,
        max_nodes: args.max_nodes,
        max_edges: args.max_edges,
        ..ActionGraphParams::default()
    };
    let graph = methods::build(&world, &knowledge, method, &params)
        .with_context(|| format!("{}: building the action graph", args.scenario.display()))?;
    let built = Instant::now();
    let result = graph.plan(&knowledge);
    let planned = Instant::now();
    let execution = result
        .best_plan()
        .map(|plan| planner::executability::check_plan(&world, &knowledge, plan).map(|_| ()));

    let report = PlanReport::new(
        &world,
        &knowledge,
        method.name(),
        (
            graph.graph.layers.len(),
            graph.graph.node_count(),
            graph.graph.edge_count(),
        ),
        (
            (built - started).as_secs_f64() * 1e3,
            (planned - built).as_secs_f64() * 1e3,
        ),
        &result,
        execution.as_ref(),
    );
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_text(&knowledge));
    }
    if let Some(out) = &args.svg {
        let title = format!("{} · {}", world.name, method.name());
        super::write_file(
            out,
            &runtime::draw::plan::render(&world, &graph.graph, &result, &knowledge, &title),
        )?;
    }
    if let Some(out) = &args.dot {
        super::write_file(out, &graph.graph.to_dot(&world, &knowledge))?;
    }
    Ok(if report.best.is_some() {
        Outcome::Reached
    } else {
        Outcome::Unreachable
    })
}
