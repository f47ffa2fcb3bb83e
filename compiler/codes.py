"""The diagnostic codes, one named constant each, and :data:`REGISTRY` (code -> one-line meaning).

Passes, the runtime and the targets name a code by its constant (``codes.UNKNOWN_NAME``), never by its string
(``"E101"``): a test (tests/test_codes.py) keeps bare code strings out of the sources but this module.
The code itself is what users see (``error[E101]``) and what ``docs/diagnostics.md`` documents, with a bad
and a fixed example per code (tests/test_docs.py keeps the two in step). Codes are stable: never renumber,
never reuse a code, only add (a constant here and a line in :data:`REGISTRY`).

Codes by family: ``E0xx`` syntax, ``E1xx`` names, ``E2xx`` relations, ``E3xx`` holding, ``E4xx`` robot,
``E5xx`` expressions, ``E6xx`` world and files, ``E7xx`` program structure, ``E8xx`` solving, ``E90x``
lowering and targets, ``E95x`` static checks, ``W…`` warnings, ``L…`` LM programs, ``E999`` compiler bugs.
This module imports nothing: every layer may use it.
"""

from __future__ import annotations


# E0xx: syntax, reported by the parse pass (compiler/parse.py, grammar/syntax_errors.py): tokens,
# parentheses, forms, clauses and keyword arguments.
INVALID_TOKEN = "E001"
UNEXPECTED_TOKEN = "E002"
UNCLOSED_PAREN = "E003"
UNMATCHED_CLOSING_PAREN = "E004"
UNKNOWN_INSTRUCTION = "E006"
RELATION_WITHOUT_SUR = "E007"
CLAUSE_NOT_ALLOWED = "E008"
CLAUSE_TWICE = "E009"
OPERATOR_WITHOUT_SPACES = "E010"
UNTERMINATED_STRING = "E011"
MALFORMED_NUMBER = "E012"
BAD_KEYWORD_ARGUMENT = "E013"
WRONG_COMPONENT_COUNT = "E014"
UNKNOWN_CLAUSE = "E015"
TEXT_OUTSIDE_FORM = "E016"
NESTED_TOO_DEEPLY = "E017"

# E1xx: names: resolving a name of the program or the world to one entity of the right kind.
UNKNOWN_NAME = "E101"
AMBIGUOUS_NAME = "E102"
DECLARED_TWICE = "E103"
WRONG_KIND = "E104"
MALFORMED_QUALIFIED_NAME = "E105"

# E2xx: relations and who moves (thesis §3.5): which side of a relation moves, and whether the two sides
# can be related (frames with frames, contacts between real entities with a contact primitive).
BOTH_SIDES_MOVE = "E201"
NEITHER_SIDE_MOVES = "E202"
SAME_SOLID_RELATION = "E203"
FRAME_TO_NON_FRAME = "E204"
CONTACT_NOT_REAL = "E205"
NO_CONTACT_PRIMITIVE = "E206"
SITUATION_FORM_NOT_ALLOWED = "E207"

# E3xx: holding, checked flow-sensitively: SAISIR, LACHER and ASSEMBLER against what the robot holds.
ALREADY_HOLDING = "E301"
HOLDING_NOTHING = "E302"
GRASPED_OBJECT_UNKNOWN = "E303"
GRASPING_FIXED_SOLID = "E304"
OBJECT_MISMATCH = "E305"
CANNOT_ASSEMBLE = "E306"

# E4xx: the robot and its joints: joint coordinates against the arm, the robot description itself.
JOINT_COUNT = "E401"
JOINT_OUT_OF_LIMITS = "E402"
UNUSABLE_ROBOT = "E403"

# E5xx: expressions and variables: types, assignment before use, EFFORT and CORRIGER clauses, constants.
UNASSIGNED_VARIABLE = "E501"
TYPE_MISMATCH = "E502"
MALFORMED_EFFORT = "E503"
UNBOUNDED_CORRECTION = "E504"
VARIABLE_TYPE_CHANGED = "E505"
WORLD_VALUE_NOT_CONSTANT = "E506"
ZERO_DIRECTION = "E507"
CONSTANT_OUT_OF_RANGE = "E508"
DIVISION_BY_ZERO = "E509"

# E6xx: world files and input files: geometry, polyhedra, declarations, reading files and where from.
INVALID_GEOMETRY = "E601"
FACE_OFF_PLANE = "E602"
MALFORMED_POLYHEDRON = "E603"
MISSING_OR_REPEATED_DECLARATION = "E604"
WORLD_FILE_UNREADABLE = "E605"
INPUT_UNREADABLE = "E606"
FILE_OUTSIDE_ALLOWED_FOLDERS = "E607"

# E7xx: program structure: INIT-GEO / FIN-GEO, RESTAURATION-BASE, named situations in order.
INIT_GEO_MISPLACED = "E701"
AFTER_FIN_GEO = "E702"
NOTHING_SAVED = "E703"
SITUATION_ORDER = "E704"

# E8xx: solving situations (docs/solver.md): inconsistent relations, a method that finds no solution.
INCONSISTENT_SITUATION = "E801"
SOLVER_NO_SOLUTION = "E802"

# E90x: lowering and the targets: what the IR or the LM target cannot express.
LM_CANNOT_SOLVE_AT_RUN_TIME = "E901"
CONTACT_POSE_NOT_STATIC = "E903"
CONSTANT_NEEDED = "E904"
SEVERAL_CORRECTED_SOLIDS = "E905"
LM_CANNOT_EXPRESS_MOTION = "E906"
INCOMPATIBLE_CONTACT = "E907"
KEPT_CONTACT_NOT_MADE = "E908"

# E95x: static checks of the lowered IR before running (compiler/static_checks.py): reach, transfers
# through FIXE solids, where contacts are made, the robot's start.
UNREACHABLE = "E951"
TRANSFER_THROUGH_FIXED = "E952"
CONTACT_OFF_FACE = "E953"
ROBOT_STARTS_INSIDE = "E954"
CONTACT_SOUGHT_AWAY = "E955"

# Wxxx: warnings, which do not change the exit status (W95x: from the static checks).
VECTOR_NORMALISED = "W001"
SITUATION_VALUE_UNUSED = "W002"
NOT_CONVEX = "W003"
FOREIGN_MODEL_FILE = "W004"
MESH_NOT_FOUND = "W005"
CONTACT_FROM_LAST_POSE = "W006"
CONTACT_MOVE_MISSES_POSE = "W007"
CONTACTS_WITHIN_UNCERTAINTY = "W008"
CONTACT_NEARLY_PARALLEL = "W951"
LARGE_DIS_MAX = "W952"

# Lxxx: LM programs (`lmobj run prog.lm`): LM syntax (L0xx), names (L1xx), types and functions (L2xx),
# the world the program runs in (L3xx).
LM_SYNTAX_ERROR = "L001"
LM_UNCLOSED_COMMENT = "L002"
LM_UNDECLARED = "L101"
LM_DECLARED_TWICE = "L102"
LM_NOT_ASSIGNABLE = "L103"
LM_TYPE_MISMATCH = "L201"
LM_UNKNOWN_FUNCTION = "L202"
LM_ARGUMENT_COUNT = "L203"
LM_NO_WORLD = "L301"
LM_UNKNOWN_SOLID = "L302"

# E999: a compiler bug (an exception nothing expected); exit status 4.
INTERNAL_ERROR = "E999"


#: code -> one-line meaning, the titles of docs/diagnostics.md's sections.
REGISTRY: dict[str, str] = {
    # E0xx
    INVALID_TOKEN: "invalid character or token",
    UNEXPECTED_TOKEN: "unexpected token",
    UNCLOSED_PAREN: "unclosed parenthesis",
    UNMATCHED_CLOSING_PAREN: "unmatched closing parenthesis",
    UNKNOWN_INSTRUCTION: "unknown instruction",
    RELATION_WITHOUT_SUR: "relation without SUR",
    CLAUSE_NOT_ALLOWED: "clause not allowed in this instruction",
    CLAUSE_TWICE: "clause given twice",
    OPERATOR_WITHOUT_SPACES: "operator needs spaces around it",
    UNTERMINATED_STRING: "unterminated string",
    MALFORMED_NUMBER: "malformed number",
    BAD_KEYWORD_ARGUMENT: "unknown or repeated keyword argument",
    WRONG_COMPONENT_COUNT: "wrong number of components",
    UNKNOWN_CLAUSE: "unknown clause or keyword",
    TEXT_OUTSIDE_FORM: "text outside any form",
    NESTED_TOO_DEEPLY: "nested too deeply",
    # E1xx
    UNKNOWN_NAME: "unknown name",
    AMBIGUOUS_NAME: "ambiguous short name",
    DECLARED_TWICE: "name declared twice",
    WRONG_KIND: "wrong kind of entity",
    MALFORMED_QUALIFIED_NAME: "malformed qualified name",
    # E2xx
    BOTH_SIDES_MOVE: "both sides of a relation move",
    NEITHER_SIDE_MOVES: "neither side of a relation moves",
    SAME_SOLID_RELATION: "both sides of a relation belong to the same solid",
    FRAME_TO_NON_FRAME: "a frame related to something that is not a frame",
    CONTACT_NOT_REAL: "contact relation between entities that are not both real",
    NO_CONTACT_PRIMITIVE: "contact type has no contact primitive",
    SITUATION_FORM_NOT_ALLOWED: "situation form not allowed here",
    # E3xx
    ALREADY_HOLDING: "SAISIR while already holding an object",
    HOLDING_NOTHING: "LACHER while holding nothing",
    GRASPED_OBJECT_UNKNOWN: "object of SAISIR cannot be inferred",
    GRASPING_FIXED_SOLID: "grasping a fixed solid",
    OBJECT_MISMATCH: "named object does not match the situation",
    CANNOT_ASSEMBLE: "ASSEMBLER of solids that cannot move together",
    # E4xx
    JOINT_COUNT: "wrong number of joint coordinates",
    JOINT_OUT_OF_LIMITS: "joint coordinate outside the joint's limits",
    UNUSABLE_ROBOT: "robot description cannot be used",
    # E5xx
    UNASSIGNED_VARIABLE: "variable used before assignment",
    TYPE_MISMATCH: "type mismatch",
    MALFORMED_EFFORT: "malformed EFFORT condition",
    UNBOUNDED_CORRECTION: "CORRIGER without SUIVANT or AMPLITUDE",
    VARIABLE_TYPE_CHANGED: "variable assigned a value of another type",
    WORLD_VALUE_NOT_CONSTANT: "world values must be constants",
    ZERO_DIRECTION: "a direction that is the zero vector",
    CONSTANT_OUT_OF_RANGE: "a constant out of range",
    DIVISION_BY_ZERO: "a division by a constant zero",
    # E6xx
    INVALID_GEOMETRY: "invalid geometry",
    FACE_OFF_PLANE: "face polygon not on its plane",
    MALFORMED_POLYHEDRON: "malformed polyhedron",
    MISSING_OR_REPEATED_DECLARATION: "missing or repeated declaration",
    WORLD_FILE_UNREADABLE: "world file cannot be found or read",
    INPUT_UNREADABLE: "input file cannot be read",
    FILE_OUTSIDE_ALLOWED_FOLDERS: "a file outside the folders a program may read",
    # E7xx
    INIT_GEO_MISPLACED: "INIT-GEO misplaced or repeated",
    AFTER_FIN_GEO: "instruction after FIN-GEO",
    NOTHING_SAVED: "RESTAURATION-BASE with nothing saved",
    SITUATION_ORDER: "named situation used before its definition or defined twice",
    # E8xx
    INCONSISTENT_SITUATION: "inconsistent situation",
    SOLVER_NO_SOLUTION: "the chosen solver method finds no solution",
    # E90x
    LM_CANNOT_SOLVE_AT_RUN_TIME: "the LM target cannot express a run-time solve",
    CONTACT_POSE_NOT_STATIC: "contact parameters need a pose known before the program runs",
    CONSTANT_NEEDED: "a constant value is needed",
    SEVERAL_CORRECTED_SOLIDS: "a target depends on several corrected solids",
    LM_CANNOT_EXPRESS_MOTION: "the LM target cannot express this motion",
    INCOMPATIBLE_CONTACT: "a contact incompatible with a kept one",
    KEPT_CONTACT_NOT_MADE: "a kept contact that is not made",
    # E95x
    UNREACHABLE: "tool target out of the robot's reach",
    TRANSFER_THROUGH_FIXED: "transfer through a fixed solid",
    CONTACT_OFF_FACE: "contact made off the bounded face",
    ROBOT_STARTS_INSIDE: "the robot starts inside a fixed solid",
    CONTACT_SOUGHT_AWAY: "a contact sought along a direction that never meets it",
    # Wxxx
    VECTOR_NORMALISED: "vector normalised",
    SITUATION_VALUE_UNUSED: "value of VRF-SITUATION unused",
    NOT_CONVEX: "polyhedron is not convex",
    FOREIGN_MODEL_FILE: "model restored from a file not written by this program",
    MESH_NOT_FOUND: "mesh file not found",
    CONTACT_FROM_LAST_POSE: "contact parameters from the last known pose",
    CONTACT_MOVE_MISSES_POSE: "a contact move cannot reach the situation's pose",
    CONTACTS_WITHIN_UNCERTAINTY: "contacts that hold together only within the uncertainty",
    CONTACT_NEARLY_PARALLEL: "contact sought nearly parallel to its plane",
    LARGE_DIS_MAX: "implausibly large dis-max",
    # Lxxx
    LM_SYNTAX_ERROR: "LM syntax error",
    LM_UNCLOSED_COMMENT: "LM comment never closed",
    LM_UNDECLARED: "LM name not declared",
    LM_DECLARED_TWICE: "LM name declared twice",
    LM_NOT_ASSIGNABLE: "LM name cannot be assigned",
    LM_TYPE_MISMATCH: "LM type mismatch",
    LM_UNKNOWN_FUNCTION: "unknown LM function",
    LM_ARGUMENT_COUNT: "wrong number of arguments to an LM function",
    LM_NO_WORLD: "no world for the LM program",
    LM_UNKNOWN_SOLID: "LM OBJET names no solid of the world",
    # E999
    INTERNAL_ERROR: "internal compiler error",
}
