//! The planner: a task's goal conjunction turned into an ordered list of skills.
//!
//! Order: opening and switching on come first (a drawer must be open before something goes
//! in, the stove on before the pot goes on it), then the pick-and-place goals in the order the
//! BDDL file lists them (LIBERO-10's two-object tasks), then closing and switching off (close
//! after in). Putting something into a site that rides on a moving part (a drawer) adds an
//! implied `open` of that site right before it, active only while the `in` goal does not hold
//! (so that closing the drawer afterwards does not re-open it). The expert executes the first
//! active skill whose predicate does not hold yet, so the plan is re-evaluated from the scene
//! every step and holds no memory. An object that goes into a drawer and stands under the
//! drawer's open footprint is first moved out from under it, before the drawer is opened
//! ([`super::make_room`]). `on(A, region)` goals of instructions that start with
//! "push" are pushes, not pick-and-place.

use crate::scene::{PredicateSpec, SceneFile};

/// Where a pick-and-place skill puts its object.
#[derive(Debug, Clone, PartialEq)]
pub enum Destination {
    /// On or into another object (plate, basket, bowl).
    Object(String),
    /// A table region (rectangle in the world's xy).
    Region(String),
    /// A fixture site (cabinet top, drawer compartment, stove cook region, microwave).
    Site(String),
    /// Anywhere on a fixture.
    Fixture(String),
    /// Out from under the open footprint of the drawer `site` rides on, onto the table
    /// ([`make_room`](super::make_room)); `object` is the one moved.
    Clear {
        /// The drawer compartment.
        site: String,
        /// The object moved (the other objects are kept clear of).
        object: String,
    },
}

/// One skill of a plan.
#[derive(Debug, Clone, PartialEq)]
pub enum Skill {
    /// Pick `object` and put it on (`inside == false`) or into its destination.
    PickPlace {
        /// Object to move.
        object: String,
        /// Where it goes.
        destination: Destination,
        /// `In` rather than `On` (drop from above the opening).
        inside: bool,
    },
    /// Push `object` across the table until its goal holds (`on` a table region).
    Push {
        /// Object to push.
        object: String,
        /// The region it goes to.
        region: String,
    },
    /// Open, close, turn on or turn off an articulated fixture (`predicate` is LIBERO's name).
    Articulate {
        /// Fixture or fixture site named by the goal.
        target: String,
        /// `open`, `close`, `turn_on` or `turn_off`.
        predicate: String,
    },
}

/// A goal predicate and the skill that makes it true.
#[derive(Debug, Clone)]
pub struct PlanStep {
    /// The goal predicate this step satisfies.
    pub goal: PredicateSpec,
    /// The skill.
    pub skill: Skill,
    /// The step is skipped while this predicate holds (implied steps: open before in).
    pub unless: Option<PredicateSpec>,
}

/// Why no plan exists for a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The goal has a predicate the expert has no skill for.
    #[error("no skill for goal predicate {predicate}({args})", args = .args.join(", "))]
    Unsupported {
        /// Predicate name.
        predicate: String,
        /// Its arguments.
        args: Vec<String>,
    },
    /// An argument names nothing in the scene.
    #[error("goal {predicate}: {name} is no object, region, site or fixture of the scene")]
    Unknown {
        /// Predicate name.
        predicate: String,
        /// The unknown name.
        name: String,
    },
    /// The scene has no goal.
    #[error("the scene has no goal")]
    NoGoal,
}

fn rank(p: &str) -> u8 {
    match p {
        "open" | "turn_on" => 0,
        "on" | "in" => 1,
        _ => 2,
    }
}

/// The plan for a scene's goal.
pub fn plan(scene: &SceneFile) -> Result<Vec<PlanStep>, PlanError> {
    if scene.goal.is_empty() {
        return Err(PlanError::NoGoal);
    }
    let mut goals: Vec<&PredicateSpec> = scene.goal.iter().collect();
    goals.sort_by_key(|g| rank(&g.predicate));
    let push = scene
        .instruction
        .trim_start()
        .to_lowercase()
        .starts_with("push");
    let steps: Vec<PlanStep> = goals
        .into_iter()
        .map(|g| {
            let arg = |i: usize| g.args.get(i).cloned().unwrap_or_default();
            let skill = match g.predicate.as_str() {
                "on" | "in" => {
                    let object = arg(0);
                    if !scene.objects.iter().any(|o| o.name == object) {
                        return Err(PlanError::Unknown {
                            predicate: g.predicate.clone(),
                            name: object,
                        });
                    }
                    let d = arg(1);
                    let destination = if scene.objects.iter().any(|o| o.name == d) {
                        Destination::Object(d)
                    } else if scene.regions.iter().any(|r| r.name == d) {
                        Destination::Region(d)
                    } else if scene.sites.iter().any(|s| s.name == d) {
                        Destination::Site(d)
                    } else if scene.fixtures.iter().any(|f| f.name == d) {
                        Destination::Fixture(d)
                    } else {
                        return Err(PlanError::Unknown {
                            predicate: g.predicate.clone(),
                            name: d,
                        });
                    };
                    match destination {
                        Destination::Region(region) if push && g.predicate == "on" => {
                            Skill::Push { object, region }
                        }
                        destination => Skill::PickPlace {
                            object,
                            destination,
                            inside: g.predicate == "in",
                        },
                    }
                }
                "open" | "close" | "turn_on" | "turn_off" => Skill::Articulate {
                    target: arg(0),
                    predicate: g.predicate.clone(),
                },
                _ => {
                    return Err(PlanError::Unsupported {
                        predicate: g.predicate.clone(),
                        args: g.args.clone(),
                    });
                }
            };
            Ok(PlanStep {
                goal: g.clone(),
                skill,
                unless: None,
            })
        })
        .collect::<Result<_, _>>()?;
    // Implied opening before putting something into a site on a moving part.
    let mut out = Vec::with_capacity(steps.len() + 1);
    for s in steps {
        if let Skill::PickPlace {
            destination: Destination::Site(site),
            inside: true,
            ..
        } = &s.skill
            && scene
                .sites
                .iter()
                .any(|x| &x.name == site && x.part.is_some())
            && !scene
                .goal
                .iter()
                .any(|g| g.predicate == "open" && g.args.first() == Some(site))
        {
            out.push(PlanStep {
                goal: PredicateSpec {
                    predicate: "open".into(),
                    args: vec![site.clone()],
                },
                skill: Skill::Articulate {
                    target: site.clone(),
                    predicate: "open".into(),
                },
                unless: Some(s.goal.clone()),
            });
        }
        out.push(s);
    }
    // Making room under a drawer: an object that goes into a drawer is moved out from under
    // the drawer's open footprint before the drawer is opened (skipped once it is open).
    let mut i = 0;
    while i < out.len() {
        if let Skill::PickPlace {
            object,
            destination: Destination::Site(site),
            inside: true,
        } = &out[i].skill
            && super::make_room::is_drawer_site(scene, site)
            && let Some(k) = out[..i]
                .iter()
                .position(|p| p.goal.predicate == "open" && p.goal.args.first() == Some(site))
        {
            let step = PlanStep {
                goal: PredicateSpec {
                    predicate: super::make_room::PREDICATE.into(),
                    args: vec![object.clone(), site.clone()],
                },
                skill: Skill::PickPlace {
                    object: object.clone(),
                    destination: Destination::Clear {
                        site: site.clone(),
                        object: object.clone(),
                    },
                    inside: false,
                },
                unless: Some(out[k].goal.clone()),
            };
            out.insert(k, step);
            i += 1;
        }
        i += 1;
    }
    Ok(out)
}
