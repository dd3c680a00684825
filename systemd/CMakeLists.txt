# The unit, its service user and the udev rules. Their directories come from
# systemd's pkg-config file where the system has one, and can be set (e.g.
# for packaging into a staging root).
pkg_get_variable(LENSLET_DEFAULT_UNIT_DIR systemd systemdsystemunitdir)
pkg_get_variable(LENSLET_DEFAULT_SYSUSERS_DIR systemd sysusersdir)
if(NOT LENSLET_DEFAULT_UNIT_DIR)
  set(LENSLET_DEFAULT_UNIT_DIR /lib/systemd/system)
endif()
if(NOT LENSLET_DEFAULT_SYSUSERS_DIR)
  set(LENSLET_DEFAULT_SYSUSERS_DIR /usr/lib/sysusers.d)
endif()
set(LENSLET_SYSTEMD_UNIT_DIR ${LENSLET_DEFAULT_UNIT_DIR} CACHE PATH "Where lenslet.service goes")
set(LENSLET_SYSUSERS_DIR ${LENSLET_DEFAULT_SYSUSERS_DIR} CACHE PATH "Where the sysusers.d file goes")
set(LENSLET_UDEV_RULES_DIR /lib/udev/rules.d CACHE PATH "Where the udev rules go")

configure_file(lenslet.service ${CMAKE_CURRENT_BINARY_DIR}/lenslet.service @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lenslet.service DESTINATION ${LENSLET_SYSTEMD_UNIT_DIR})
install(FILES lenslet.sysusers DESTINATION ${LENSLET_SYSUSERS_DIR} RENAME lenslet.conf)
install(FILES 70-lenslet.rules DESTINATION ${LENSLET_UDEV_RULES_DIR})
