// The research harness, included on purpose beside the library (dpa/dpa.hpp): the experiment grid
// runner (resumable, shardable results CSV, paired sign tests; POSIX signals for a clean stop), SVG
// pictures and charts, terminal progress output, and the example world, the Treasure Game.
#pragma once

#include "dpa/dpa.hpp"

// experiments
#include "dpa/agent/experiment.hpp"

// pictures and progress
#include "dpa/io/chart.hpp"
#include "dpa/io/progress.hpp"
#include "dpa/io/svg.hpp"

// the example world
#include "dpa/envs/treasure_game/domains.hpp"
#include "dpa/envs/treasure_game/game.hpp"
#include "dpa/envs/treasure_game/render.hpp"
