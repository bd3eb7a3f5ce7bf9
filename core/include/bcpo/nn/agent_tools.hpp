#pragma once
// The old name of bcpo/nn/learner_tools.hpp (agents and encoders use it): kept so that plugins
// written against it still compile.
#include "bcpo/nn/learner_tools.hpp"
