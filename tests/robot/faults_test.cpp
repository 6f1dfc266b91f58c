#include "loop_util.hpp"
