// The library's umbrella header: the portable library in one include (standard C++, Eigen and fmt;
// file input and output use POSIX where it is there). The research harness (experiment runner,
// SVG pictures, progress output, the Treasure Game) is in dpa/harness.hpp. Programs that use one
// layer only (say, the learners or the planner) compile faster including that layer's headers.
#pragma once

// core: vocabulary, datasets, the policy concepts
#include "dpa/core/concepts.hpp"
#include "dpa/core/csv.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/parallel.hpp"
#include "dpa/core/random.hpp"
#include "dpa/core/stopwatch.hpp"
#include "dpa/core/types.hpp"

// learn: the default statistical policies
#include "dpa/learn/dbscan.hpp"
#include "dpa/learn/precondition_svm.hpp"
#include "dpa/learn/kde.hpp"
#include "dpa/learn/model_selection.hpp"
#include "dpa/learn/svm.hpp"

// abstraction: skills to symbols
#include "dpa/abstraction/abstraction.hpp"
#include "dpa/abstraction/describe.hpp"

// ppddl and planning
#include "dpa/planning/search.hpp"
#include "dpa/planning/simulate.hpp"
#include "dpa/planning/task.hpp"
#include "dpa/ppddl/ast.hpp"
#include "dpa/ppddl/parser.hpp"
#include "dpa/ppddl/writer.hpp"

// options and the agent loop
#include "dpa/agent/discover_plan_act.hpp"
#include "dpa/agent/fidelity.hpp"
#include "dpa/agent/goal_selector.hpp"
#include "dpa/agent/plan_trace.hpp"
#include "dpa/agent/state_to_symbols.hpp"
#include "dpa/options/discovery.hpp"
#include "dpa/options/explore.hpp"
#include "dpa/options/option.hpp"
#include "dpa/options/search.hpp"
