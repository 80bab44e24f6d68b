# The runtime links for arm-none-eabi without malloc, new or exceptions:
# build the cortex-m4 link probe through its preset and check its symbols.
add_test(NAME freestanding.runtime_links_bare_metal
  COMMAND bash -c "cmake --preset cortex-m4 >/dev/null && cmake --build --preset cortex-m4 --target runtime_link_probe >/dev/null && tests/freestanding/check_symbols.sh build/cortex-m4/bin/runtime_link_probe"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(freestanding.runtime_links_bare_metal PROPERTIES LABELS cross TIMEOUT 600)

# The checker itself must fail on a binary that does use the heap.
add_test(NAME freestanding.checker_rejects_malloc
  COMMAND bash -c "set -e; d=$(mktemp -d); printf '#include <stdlib.h>\\nint main(void){return malloc(4)!=0;}\\n' > $d/m.c; cc $d/m.c -o $d/m; ! tests/freestanding/check_symbols.sh $d/m nm 2>/dev/null"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
