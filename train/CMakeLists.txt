# r2s2::train: the R2-S2 trainer on LibTorch (CPU). LibTorch stays private: public headers use only the
# standard library and r2s2 types.
file(GLOB R2S2_TRAIN_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_train ${R2S2_TRAIN_SOURCES})
add_library(r2s2::train ALIAS r2s2_train)
set_target_properties(r2s2_train PROPERTIES OUTPUT_NAME r2s2_train EXPORT_NAME train
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_train PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(r2s2_train
  PUBLIC r2s2::core
  # core_detail: the strict JSON reader of every config loader (build tree only, hence BUILD_INTERFACE).
  PRIVATE torch nlohmann_json::nlohmann_json $<BUILD_INTERFACE:r2s2::core_detail>)
# LibTorch headers are heavy: one precompiled header for every torch-using source.
target_precompile_headers(r2s2_train PRIVATE <torch/torch.h>)
r2s2_warnings(r2s2_train)
install(TARGETS r2s2_train EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
