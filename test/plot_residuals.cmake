# Fits the bundled CAVE table, writes residuals, draws the figures and checks every PNG is there.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
foreach(step
    "${FIT};${DATA}/cave_calibration.csv;-o;${WORK}/cal.yaml;--length-unit;ft"
    "${EVAL};${WORK}/cal.yaml;${DATA}/cave_validation.csv;--residuals;${WORK}/res.csv"
    "/usr/bin/python3;${PLOT};${WORK}/res.csv;${WORK}/cave")
  execute_process(COMMAND ${step} RESULT_VARIABLE rc OUTPUT_QUIET)
  if(rc)
    message(FATAL_ERROR "failed (${rc}): ${step}")
  endif()
endforeach()
foreach(f fig1_fig5_surface fig2_x fig3_hist fig4_azimuth)
  file(SIZE ${WORK}/cave_${f}.png size)
  if(size LESS 10000)
    message(FATAL_ERROR "cave_${f}.png is missing or empty")
  endif()
endforeach()
