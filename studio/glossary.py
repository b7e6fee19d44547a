"""What every figure and term means, in one sentence each, for the studio and the CLI.

Pure Python (no MuJoCo, no numpy): the studio's Glossary folder and hover help, the
command line's text output and the report can all read it.

- ``TERMS``: the terms the figures use (F, C_eff, MVC, 3CC-r, share, objective,
  endurance, strength left, ...), one sentence each.
- ``DIRECTION`` and ``UNIT``: for each figure, which way is better and its unit;
  ``figure_note(name)`` is the two together as the studio prints them.
- ``COMPARABLE``: what an F may be compared with (only layouts scored by the same
  simulated user, design and person).
- ``MUSCLE_NAMES``: each of the arm's 32 muscle codes (``studio.sim.body.MUSCLES``, in
  that order) by its plain name: where it is and the anatomical name, e.g. ``DELT1``:
  "front of the shoulder (anterior deltoid)".

Source of the muscle codes: the MoBL-ARMS upper-limb model (Holzbaur, Murray and Delp
2005, "A model of the upper extremity for simulating musculoskeletal surgery and
analyzing neuromuscular control", Annals of Biomedical Engineering 33(6); Saul et al.
2015, "Benchmarking of dynamic simulation predictions in two software platforms using an
upper limb musculoskeletal model", Computer Methods in Biomechanics and Biomedical
Engineering 18(13)), whose muscle names myo-sim's ``myoarm`` keeps (MyoSuite's model
library, ``myo_sim/models/arm/assets/myoarm_r_tendon.xml``: ``DELT1`` ... ``PQ``; the left
arm's carry ``_l``). The plain names are the standard anatomical names of those muscles
and their parts (the deltoid's anterior, middle and posterior heads; pectoralis major's
clavicular, sternal and costal parts; latissimus dorsi's thoracic, lumbar and iliac parts).
"""

from __future__ import annotations

#: The muscle codes in the order of ``studio.sim.body.MUSCLES`` (a test keeps them equal).
MUSCLE_CODES = ("DELT1", "DELT2", "DELT3", "SUPSP", "INFSP", "SUBSC", "TMIN", "TMAJ",
                "PECM1", "PECM2", "PECM3", "LAT1", "LAT2", "LAT3", "CORB",
                "TRIlong", "TRIlat", "TRImed", "ANC", "SUP", "BIClong", "BICshort", "BRA",
                "BRD", "ECRL", "ECRB", "ECU", "FCR", "FCU", "PL", "PT", "PQ")

#: Muscle code -> its plain name: where it is, then the anatomical name in brackets.
MUSCLE_NAMES = {
    "DELT1": "front of the shoulder (anterior deltoid)",
    "DELT2": "side of the shoulder (middle deltoid)",
    "DELT3": "back of the shoulder (posterior deltoid)",
    "SUPSP": "top of the shoulder blade, lifts the arm (supraspinatus, rotator cuff)",
    "INFSP": "back of the shoulder blade, turns the arm out (infraspinatus, rotator cuff)",
    "SUBSC": "front of the shoulder blade, turns the arm in (subscapularis, rotator cuff)",
    "TMIN": "outer edge of the shoulder blade, turns the arm out (teres minor, rotator cuff)",
    "TMAJ": "lower shoulder blade to the upper arm, pulls the arm down (teres major)",
    "PECM1": "upper chest (pectoralis major, clavicular part)",
    "PECM2": "middle chest (pectoralis major, sternal part)",
    "PECM3": "lower chest (pectoralis major, costal part)",
    "LAT1": "upper back (latissimus dorsi, thoracic part)",
    "LAT2": "middle back (latissimus dorsi, lumbar part)",
    "LAT3": "lower back (latissimus dorsi, iliac part)",
    "CORB": "inner upper arm, raises the arm forward (coracobrachialis)",
    "TRIlong": "back of the upper arm, long head (triceps brachii, long head)",
    "TRIlat": "back of the upper arm, outer head (triceps brachii, lateral head)",
    "TRImed": "back of the upper arm, inner head (triceps brachii, medial head)",
    "ANC": "back of the elbow, straightens it (anconeus)",
    "SUP": "forearm below the elbow, turns the palm up (supinator)",
    "BIClong": "front of the upper arm, long head (biceps brachii, long head)",
    "BICshort": "front of the upper arm, short head (biceps brachii, short head)",
    "BRA": "front of the upper arm under the biceps, bends the elbow (brachialis)",
    "BRD": "thumb side of the forearm, bends the elbow (brachioradialis)",
    "ECRL": "back of the forearm, thumb side, lifts the wrist (extensor carpi radialis longus)",
    "ECRB": "back of the forearm, thumb side, lifts the wrist (extensor carpi radialis brevis)",
    "ECU": "back of the forearm, little-finger side (extensor carpi ulnaris)",
    "FCR": "palm side of the forearm, thumb side, bends the wrist (flexor carpi radialis)",
    "FCU": "palm side of the forearm, little-finger side, bends the wrist (flexor carpi ulnaris)",
    "PL": "middle of the palm side of the forearm, bends the wrist (palmaris longus)",
    "PT": "forearm near the elbow, turns the palm down (pronator teres)",
    "PQ": "forearm near the wrist, turns the palm down (pronator quadratus)",
}

#: What an effort figure may be compared with.
COMPARABLE = ("compare F only between layouts scored by the same simulated user (planner or "
              "RL), design, person and trials; it is not an absolute prediction of human "
              "fatigue")

#: Term -> one sentence.
TERMS = {
    "F": "Effort of a trial: the sum of C_eff over its control steps (every 50 ms); lower "
         "is better; " + COMPARABLE + ".",
    "F_i": "The part of F spent moving to button i (from rest for the first press, from "
           "the previous button after); lower is better.",
    "C_eff": "Instantaneous effort cost ||MA - TL|| over the 32 muscles, in fractions of "
             "MVC: how far the active motor units lag behind the load asked of them; lower "
             "is better.",
    "MVC": "Maximum voluntary contraction: the most force a muscle can make; activations, "
           "loads and fatigue are fractions of it.",
    "3CC-r": "The three-compartment fatigue model with rest recovery (Xia and Frey-Law; "
             "Looft et al.): each muscle's motor units are active (MA), resting (MR) or "
             "fatigued (MF), MA + MR + MF = 1.",
    "TL": "Target load: the activation the simulated user asks of a muscle at a step "
          "(fraction of MVC).",
    "MF": "The fatigued fraction of a muscle's motor units (0 fresh, 1 spent); lower is "
          "better.",
    "capacity": "1 - MF: the fraction of a muscle's strength left; higher is better.",
    "activation": "How strongly a muscle is driven, a fraction of its maximum (0 to 1).",
    "share": "In the replay: a muscle's share of C_eff at a step, (MA - TL)^2 / ||MA - TL||^2 "
             "(the shares add up to 1). In People: a person's share of the population, "
             "the weight of their F in the mean.",
    "objective": "How the people's F make one figure: mean (share-weighted mean of each "
                 "person's F) or worst (the worst-off person's F); jobs and comparisons "
                 "optimize and test it; lower is better.",
    "worst-off": "The person with the largest F on the layout (shown only when the design "
                 "has more than one person).",
    "endurance": "On a long task, how long the arm lasts before a press can no longer be "
                 "made, in minutes; higher is better ('more than the task' when it lasts).",
    "strength left": "On a long task, each region's (shoulder, elbow, wrist) and the "
                     "weakest muscle's strength at the end, in % of maximum; higher is "
                     "better.",
    "success": "The fraction of trials in which every button was pressed within 15 s; "
               "higher is better.",
    "cost map": "Each cell's F for one press from rest of a button there, for the selected "
                "person; lower is better.",
    "simulated user": "Who presses the buttons: the planner (inverse kinematics, Fitts' "
                      "law timing, static optimization; no training) or the RL motion "
                      "agent (a trained PPO policy).",
    "completion time": "Seconds the simulated user takes to finish a trial of the task, the "
                       "mean over trials (with its SD); lower is better.",
    "neck excess": "How far the head pitch or yaw needed to look at a button from the eye "
                   "point leaves the comfortable range (pitch: 0-10 degrees down, RULA; yaw: "
                   "within 35 degrees, NUREG-0700), in degrees, the largest over the "
                   "buttons; 0 inside, lower is better.",
    "reach excess": "How far a button lies beyond the person's straight-arm reach from the "
                    "shoulder (arm plus controller), as a fraction of their shoulder-to-grip "
                    "length, the largest over the buttons; 0 inside, lower is better.",
}

#: Figure -> (unit, which way is better).
UNIT = {"F": "sum of C_eff over the trial", "F_i": "sum of C_eff of the transition",
        "C_eff": "fraction of MVC per control step", "time": "s", "success": "% of trials",
        "endurance": "min", "strength left": "% of maximum", "cost map": "F of one press",
        "completion time": "s", "neck excess": "degrees",
        "reach excess": "fraction of arm length"}
DIRECTION = {"F": "lower is better", "F_i": "lower is better", "C_eff": "lower is better",
             "time": "lower is better", "success": "higher is better",
             "endurance": "higher is better", "strength left": "higher is better",
             "cost map": "lower is better", "MF": "lower is better",
             "capacity": "higher is better", "completion time": "lower is better",
             "neck excess": "lower is better", "reach excess": "lower is better"}


#: The figures a trial is scored by (``--effort`` names), each with its unit: the one
#: wording every command's text, table and plot uses (``measure_note``, ``measure_words``).
MEASURE_WHAT = {"3cc-r": "3CC-r: sum of C_eff over the control steps",
                "ce": "Consumed Endurance: sum of CE over the control steps, percent",
                "endurance": "endurance, seconds until the arm gives out, the task's length "
                             "when it lasts",
                "strength-left": "strength left at the end, the weakest region's fraction of "
                                 "maximum"}
#: Measures where a larger value is better (``studio.design.measures.HIGHER_IS_BETTER``).
MEASURE_HIGHER = ("endurance", "strength-left")
#: What a scored figure may be compared with, as the command line says it.
COMPARABLE_SHORT = "comparable between layouts scored by the same simulated user and task"


def better(model: str = "3cc-r") -> str:
    """'lower is better' or 'higher is better' for an ``--effort`` name."""
    return "higher is better" if model in MEASURE_HIGHER else "lower is better"


def measure_note(model: str = "3cc-r") -> str:
    """'3CC-r: sum of C_eff over the control steps; lower is better': what a figure is, its
    unit and which way is better (for axis labels, colour bars, table headings)."""
    return f"{MEASURE_WHAT.get(model, model)}; {better(model)}"


def measure_words(model: str = "3cc-r") -> str:
    """``measure_note`` and what the figure is comparable with: the words every command's
    text output puts with its effort figures (``evaluate`` first)."""
    return f"{measure_note(model)}; {COMPARABLE_SHORT}"


def success_note() -> str:
    """'success: % of trials, higher is better'."""
    return f"success: {figure_note('success')}"


def figure_note(name: str) -> str:
    """'sum of C_eff over the trial, lower is better' for a figure's name."""
    return ", ".join(x for x in (UNIT.get(name), DIRECTION.get(name)) if x)


def muscle_name(code: str) -> str:
    """A muscle's plain name ('DELT1' or 'DELT1_l'); the code itself when unknown."""
    return MUSCLE_NAMES.get(code.removesuffix("_l").removesuffix("_r"), code)


def muscle_label(code: str) -> str:
    """'DELT1: front of the shoulder (anterior deltoid)'."""
    return f"{code}: {muscle_name(code)}"


def glossary_markdown() -> str:
    """The glossary as markdown: the terms, then the muscles by plain name."""
    terms = "\n".join(f"- **{t}**: {s}" for t, s in TERMS.items())
    muscles = "\n".join(f"| {c} | {MUSCLE_NAMES[c]} |" for c in MUSCLE_CODES)
    return (f"{terms}\n\n**Muscles** (codes of the MoBL-ARMS arm model, as myo-sim names "
            f"them):\n\n| Code | Muscle |\n|---|---|\n{muscles}")


#: The unit of each [canvas] placement key's value (``studio.design.design.PLACEMENT_KEYS``).
PLACEMENT_UNITS = {"distance": "m", "up": "m", "right": "m", "tilt": "deg"}


def placement_text(placement: dict[str, float]) -> str:
    """'distance 0.58 m, up -0.1 m' ('' for {}): a placement as every output writes it."""
    return ", ".join(f"{k} {v:g} {PLACEMENT_UNITS[k]}" for k, v in placement.items())
