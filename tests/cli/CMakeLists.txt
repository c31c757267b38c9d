# Bad input through the r2s2 program itself: each case must fail with a message that names the option or the
# file (PASS_REGULAR_EXPRESSION matches it; WILL_FAIL is not used because the message is what is checked).
set(R2S2_CLI_SCRATCH "${CMAKE_CURRENT_BINARY_DIR}/scratch")
file(MAKE_DIRECTORY "${R2S2_CLI_SCRATCH}/a_directory")
set(radar "${PROJECT_SOURCE_DIR}/configs/radars/paper-16ch.json")
set(scene "${PROJECT_SOURCE_DIR}/scenes/reference/urban-16.glb")

function(r2s2_cli_case name regex)
  add_test(NAME cli_${name} COMMAND $<TARGET_FILE:r2s2> ${ARGN})
  set_tests_properties(cli_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}" LABELS cli TIMEOUT 60)
endfunction()

r2s2_cli_case(sim_frame_rate_zero "--frame-rate" sim --scene ${scene} --radar ${radar} --out ${R2S2_CLI_SCRATCH}/sim0 --frame-rate 0)
r2s2_cli_case(sim_frame_rate_negative "--frame-rate" sim --scene ${scene} --radar ${radar} --out ${R2S2_CLI_SCRATCH}/sim1 --frame-rate -5)
r2s2_cli_case(sim_frames_zero "--frames" sim --scene ${scene} --radar ${radar} --out ${R2S2_CLI_SCRATCH}/sim2 --frames 0)
r2s2_cli_case(sim_scene_is_directory "--scene: File is actually a directory"
  sim --scene ${R2S2_CLI_SCRATCH}/a_directory --radar ${radar} --out ${R2S2_CLI_SCRATCH}/sim3)
r2s2_cli_case(sim_radar_is_directory "a_directory"
  sim --scene ${scene} --radar ${R2S2_CLI_SCRATCH}/a_directory --out ${R2S2_CLI_SCRATCH}/sim4)
r2s2_cli_case(process_input_is_directory "a_directory: is a directory, expected a file"
  process --radar ${radar} --in ${R2S2_CLI_SCRATCH}/a_directory --out ${R2S2_CLI_SCRATCH}/proc)
r2s2_cli_case(infer_missing_for_superres "--missing applies only to 'missing' models"
  infer --model ${PROJECT_SOURCE_DIR}/models/paper-16ch-superres.pt --in ${R2S2_CLI_SCRATCH}/none.npy
  --out ${R2S2_CLI_SCRATCH}/infer --missing 3)
