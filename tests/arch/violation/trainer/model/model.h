// A fixture of tests/arch: the header the wrong-way include names.
#pragma once
