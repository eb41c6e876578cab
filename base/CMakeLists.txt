# The base layer every other layer may use: logging with categories and one sink. It links
# nothing of ours.
ptzcal_add_library(ptzcal_base_log
  SRCS log.cpp
  DEPS Threads::Threads)

# dlopen/dlsym with clear errors, and where ptzcal's own modules are looked for (module_loader.h).
# The module directory relative to the programs' directory is compiled in, so that an install
# relocated with `cmake --install --prefix` (or staged with DESTDIR) finds its own modules; the
# configured install directory and the build tree's come after it.
set(PTZCAL_MODULE_DIR ${CMAKE_INSTALL_LIBDIR}/ptzcal CACHE INTERNAL "ptzcal's modules, relative to the install prefix")
set(PTZCAL_MODULE_BUILD_DIR ${PROJECT_BINARY_DIR}/modules CACHE INTERNAL "ptzcal's modules in the build tree")
file(RELATIVE_PATH ptzcal_module_dir_from_bindir ${CMAKE_INSTALL_FULL_SBINDIR}
     ${CMAKE_INSTALL_PREFIX}/${PTZCAL_MODULE_DIR})
ptzcal_add_library(ptzcal_base_module_loader
  SRCS module_loader.cpp
  DEPS ${CMAKE_DL_LIBS})
target_compile_definitions(ptzcal_base_module_loader PRIVATE
  PTZCAL_MODULE_DIR_FROM_BINDIR="${ptzcal_module_dir_from_bindir}"
  PTZCAL_MODULE_INSTALL_DIR="${CMAKE_INSTALL_PREFIX}/${PTZCAL_MODULE_DIR}"
  PTZCAL_MODULE_BUILD_DIR="${PTZCAL_MODULE_BUILD_DIR}")
