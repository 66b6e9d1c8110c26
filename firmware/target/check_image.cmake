# After the link of the image: it must reference no heap, no exception machinery and no RTTI.
# cmake -DNM=arm-none-eabi-nm -DIMAGE=flexarm_m7_pil.elf -P check_image.cmake; on a hit the
# image is deleted (the build fails and stays failed) and the symbols are named.
execute_process(COMMAND "${NM}" "${IMAGE}" OUTPUT_VARIABLE _symbols RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "${NM} ${IMAGE} failed (${_rc})")
endif()
set(_forbidden
    "^_?(malloc|free|calloc|realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_sbrk|_sbrk_r)$"  # the heap
    "^_Zn[wa]" "^_Zd[la]"                           # operator new, new[], delete, delete[]
    "^__cxa_" "^__gxx_personality" "^_Unwind_" "^__aeabi_unwind_cpp_pr"  # exceptions
    "^_ZTI" "^_ZTS"                                 # typeinfo (RTTI)
    "basic_string")                                 # std::string
string(REPLACE "\n" ";" _lines "${_symbols}")
set(_hits "")
foreach(_line IN LISTS _lines)
  string(REGEX REPLACE "^[0-9a-fA-F]* *[A-Za-z] " "" _name "${_line}")
  foreach(_re IN LISTS _forbidden)
    if(_name MATCHES "${_re}")
      list(APPEND _hits "${_name}")
    endif()
  endforeach()
endforeach()
if(_hits)
  file(REMOVE "${IMAGE}")
  list(JOIN _hits ", " _names)
  message(FATAL_ERROR "${IMAGE}: the image references the heap, exceptions or RTTI: ${_names}")
endif()
