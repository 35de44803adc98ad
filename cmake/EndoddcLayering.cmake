# The layering rule of the core (DESIGN.md §1): a component includes headers only of itself, of the
# header-only `common` floor and of the components it declares as dependencies (transitively).
#
# endoddc_check_layering(<root> <out_var> <component:dep,dep> ...) scans <root>/include/endoddc/<c>/
# and <root>/src/core/<c>/ of every listed component for `#include "endoddc/<other>/..."` and sets
# <out_var> to a list of violations ("file: includes <other> (allowed: ...)"), empty when clean.
# Used at configure time by the top-level CMakeLists and, through check_layering.cmake, by a test.

function(_endoddc_layer_closure component out)
  set(result "")
  set(pending ${_endoddc_layer_deps_${component}})
  while(pending)
    list(POP_FRONT pending dep)
    if(NOT dep IN_LIST result)
      list(APPEND result ${dep})
      list(APPEND pending ${_endoddc_layer_deps_${dep}})
    endif()
  endwhile()
  set(${out} ${result} PARENT_SCOPE)
endfunction()

function(endoddc_check_layering root out_var)
  set(components "")
  foreach(entry IN LISTS ARGN)
    string(REPLACE ":" ";" parts "${entry}")
    list(GET parts 0 component)
    list(LENGTH parts n)
    set(deps "")
    if(n GREATER 1)
      list(GET parts 1 dep_text)
      string(REPLACE "," ";" deps "${dep_text}")
    endif()
    set(_endoddc_layer_deps_${component} ${deps})
    list(APPEND components ${component})
  endforeach()

  set(violations "")
  foreach(component IN LISTS components)
    _endoddc_layer_closure(${component} allowed)
    list(APPEND allowed ${component} common)
    file(GLOB_RECURSE files
      "${root}/include/endoddc/${component}/*.h" "${root}/src/core/${component}/*.h"
      "${root}/src/core/${component}/*.cpp")
    foreach(file IN LISTS files)
      file(STRINGS "${file}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]endoddc/[a-z_]+/")
      foreach(line IN LISTS lines)
        string(REGEX REPLACE ".*endoddc/([a-z_]+)/.*" "\\1" included "${line}")
        if(NOT included IN_LIST allowed)
          file(RELATIVE_PATH rel "${root}" "${file}")
          list(JOIN allowed ", " allowed_text)
          list(APPEND violations "${rel}: includes endoddc/${included}/ (${component} may include: ${allowed_text})")
        endif()
      endforeach()
    endforeach()
  endforeach()
  set(${out_var} "${violations}" PARENT_SCOPE)
endfunction()
