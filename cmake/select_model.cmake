# The model a firmware build controls: -DVIRHC_MODEL=name (a model of generated_c/).
# Writes <build>/generated/virhc_model.h, which maps the model's generated names onto
# the neutral ones the protocol and firmware use, and adds it to virhc_generated.
set(VIRHC_MODEL crane CACHE STRING "the model the firmware controls (one of generated_c/)")
set(VIRHC_SELECT_MODEL_DIR ${CMAKE_CURRENT_LIST_DIR})

function(virhc_select_model generated_target generated_dir)
  if(NOT EXISTS ${generated_dir}/${VIRHC_MODEL}_dims.h)
    message(FATAL_ERROR "VIRHC_MODEL=${VIRHC_MODEL}: no ${generated_dir}/${VIRHC_MODEL}_dims.h (python -m virhc codegen)")
  endif()
  string(TOUPPER ${VIRHC_MODEL} VIRHC_MODEL_UPPER)
  set(out ${CMAKE_BINARY_DIR}/generated)
  configure_file(${VIRHC_SELECT_MODEL_DIR}/virhc_model.h.in ${out}/virhc_model.h @ONLY)
  target_include_directories(${generated_target} PUBLIC ${out})
endfunction()
