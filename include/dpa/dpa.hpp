// The umbrella header: everything most users of dpa need, in one include.
#pragma once

#include "dpa/core/concepts.hpp"
#include "dpa/core/csv.hpp"
#include "dpa/core/dataset.hpp"
#include "dpa/core/error.hpp"
#include "dpa/core/types.hpp"
