# tests/support: shared test helpers. tests/unit/<area>, tests/integration/<area>, tests/hil/<area>:
# one folder per area, each with its own CMakeLists.txt.
if(PTZCAL_PCH)
  add_subdirectory(pch)
endif()
add_subdirectory(support)
foreach(group IN ITEMS unit integration hil)
  ptzcal_add_subdirectories(${group})
endforeach()
