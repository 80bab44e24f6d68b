// A fixture of tests/arch: a sim header that includes the trainer (an arrow the wrong way).
#pragma once
#include "trainer/model/model.h"
