# design/: problem files, objectives, design spaces, the Objective (design/objective.h) and one
# target per optimiser backend, so that a missing package disables one backend only.
surfsup_add_module(design_core
  SOURCES problem.cpp objectives.cpp design_space.cpp objective.cpp difference_gradient.cpp optimizer.cpp rollout_evaluator.cpp
          code_neighbours.cpp
  PUBLIC_DEPS surfsup::sdf surfsup::sph surfsup::model surfsup::core)

set(SURFSUP_DESIGN_BACKEND_DEFS "")
set(SURFSUP_DESIGN_BACKENDS "")
find_package(NLopt CONFIG QUIET)
if(TARGET NLopt::nlopt)
  surfsup_add_module(design_nlopt SOURCES nlopt_adapter.cpp PUBLIC_DEPS surfsup::design_core PRIVATE_DEPS NLopt::nlopt)
  list(APPEND SURFSUP_DESIGN_BACKENDS surfsup_design_nlopt)
  list(APPEND SURFSUP_DESIGN_BACKEND_DEFS SURFSUP_HAVE_NLOPT)
else()
  message(STATUS "design: NLopt not found, the nlopt backend is disabled")
endif()
pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
if(IPOPT_FOUND)
  surfsup_add_module(design_ipopt SOURCES ipopt_adapter.cpp PUBLIC_DEPS surfsup::design_core PRIVATE_DEPS PkgConfig::IPOPT)
  list(APPEND SURFSUP_DESIGN_BACKENDS surfsup_design_ipopt)
  list(APPEND SURFSUP_DESIGN_BACKEND_DEFS SURFSUP_HAVE_IPOPT)
else()
  message(STATUS "design: Ipopt not found, the ipopt backend is disabled")
endif()
if(TARGET Ceres::ceres)
  surfsup_add_module(design_ceres SOURCES ceres_adapter.cpp PUBLIC_DEPS surfsup::design_core PRIVATE_DEPS Ceres::ceres)
  list(APPEND SURFSUP_DESIGN_BACKENDS surfsup_design_ceres)
  list(APPEND SURFSUP_DESIGN_BACKEND_DEFS SURFSUP_HAVE_CERES)
endif()

# surfsup::design: the backends compiled in, problem loading and (below) runs, outputs, C API.
surfsup_add_module(design
  SOURCES optimizers.cpp run.cpp sweep.cpp landscape.cpp c_api.cpp time_estimate.cpp
  PUBLIC_DEPS surfsup::design_core ${SURFSUP_DESIGN_BACKENDS}
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(surfsup_design PRIVATE ${SURFSUP_DESIGN_BACKEND_DEFS})
