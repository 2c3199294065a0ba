# Installation and the Debian package.
#   cmake --build --preset release --target package      -> build/release/anglegw_<version>_<arch>.deb
#   cpack --config build/ci/CPackConfig.cmake              (what CI does, from the ci build)
# Layout: /usr/bin/anglegw, /usr/share/anglegw/{dbc,configs} (reaching each other by the same
# relative paths as in the repository), /etc/anglegw/gateway.toml (conffile), systemd units in
# /lib/systemd/system, the system user by sysusers.d, man pages generated from the CLI's own help.
include(GNUInstallDirs)

set(ANGLEGW_SHARE ${CMAKE_INSTALL_DATADIR}/anglegw)
install(TARGETS anglegw RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/dbc/anglegw.dbc DESTINATION ${ANGLEGW_SHARE}/dbc)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/dbc/opendbc DESTINATION ${ANGLEGW_SHARE}/dbc
        FILES_MATCHING PATTERN "*.dbc" PATTERN "LICENSE" PATTERN "README.md")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ ${PROJECT_SOURCE_DIR}/sim/configs/
        DESTINATION ${ANGLEGW_SHARE}/configs FILES_MATCHING PATTERN "*.toml")

# /etc/anglegw/gateway.toml: the documented defaults (configs/gateway.toml), with the store in the
# service's state directory (/etc is read-only under ProtectSystem=strict).
set(ANGLEGW_ETC_CONFIG ${CMAKE_CURRENT_BINARY_DIR}/gateway.toml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/gateway.toml)
file(READ ${PROJECT_SOURCE_DIR}/configs/gateway.toml ANGLEGW_DEFAULTS)
string(REGEX REPLACE "\ncalib = \"[^\"]*\"( *)" "\ncalib = \"/var/lib/anglegw/anglegw-calib.json\"" ANGLEGW_DEFAULTS
       "${ANGLEGW_DEFAULTS}")
file(WRITE ${ANGLEGW_ETC_CONFIG}.tmp
     "# /etc/anglegw/gateway.toml: the gateway service's configuration (a conffile: your edits survive\n"
     "# upgrades). Point it at your bus with iface_in/iface_out, then `systemctl restart anglegw`.\n\n"
     "${ANGLEGW_DEFAULTS}")
file(COPY_FILE ${ANGLEGW_ETC_CONFIG}.tmp ${ANGLEGW_ETC_CONFIG} ONLY_IF_DIFFERENT)
install(FILES ${ANGLEGW_ETC_CONFIG} DESTINATION /etc/anglegw)

# systemd: Debian 12 keeps units in /lib/systemd/system.
install(FILES anglegw.service anglegw-can@.service anglegw-vcan@.service DESTINATION /lib/systemd/system)
install(FILES anglegw.sysusers RENAME anglegw.conf DESTINATION lib/sysusers.d)

# Man pages from the CLI's own --help (help2man), so they never drift: anglegw(1), anglegw-<cmd>(1).
find_program(HELP2MAN help2man)
if(HELP2MAN)
  set(ANGLEGW_MAN_DIR ${CMAKE_CURRENT_BINARY_DIR}/man)
  add_custom_command(OUTPUT ${ANGLEGW_MAN_DIR}/anglegw.1.gz
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${ANGLEGW_MAN_DIR}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/make-manpages.sh $<TARGET_FILE:anglegw> ${ANGLEGW_MAN_DIR} ${PROJECT_VERSION}
    DEPENDS anglegw ${CMAKE_CURRENT_SOURCE_DIR}/make-manpages.sh
    COMMENT "Man pages from anglegw --help")
  add_custom_target(manpages ALL DEPENDS ${ANGLEGW_MAN_DIR}/anglegw.1.gz)
  install(DIRECTORY ${ANGLEGW_MAN_DIR}/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 FILES_MATCHING PATTERN "*.1.gz")
else()
  message(STATUS "help2man not found: no man pages (vcan-scripts/install-deps.sh installs it)")
endif()

# /usr/share/doc/anglegw: README, copyright (DEP-5), changelog.gz (Debian format, native package).
set(ANGLEGW_CHANGELOG ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz)
add_custom_command(OUTPUT ${ANGLEGW_CHANGELOG}
  COMMAND sh -c "gzip -9nc \"$1\" > \"$2\"" sh ${CMAKE_CURRENT_SOURCE_DIR}/debian/changelog ${ANGLEGW_CHANGELOG}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/debian/changelog VERBATIM)
add_custom_target(changelog ALL DEPENDS ${ANGLEGW_CHANGELOG})
install(FILES ${PROJECT_SOURCE_DIR}/README.md debian/copyright ${ANGLEGW_CHANGELOG}
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The Debian package.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME anglegw)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_PACKAGE_CONTACT "anglegw developers <anglegw-dev@lists.anglegw.org>")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# dpkg-shlibdeps adds the libraries; the Python package needs Debian's interpreter and numpy.
if(ANGLEGW_PYTHON)
  set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, iproute2, python3 (>= 3.11), python3 (<< 3.12), python3-numpy")
  set(CPACK_DEBIAN_PACKAGE_SUGGESTS "python3-pandas, python3-distributed")
else()
  set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, iproute2")
endif()
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "CAN-bus gateway for Hall-effect angle sensors")
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "anglegw reads the raw x/y channels of a Hall-effect angle sensor (such as
Allegro's A33230) from SocketCAN, applies the end-of-line and an online-
adapted calibration (offset, amplitude, orthogonality, harmonics), computes
the angle and republishes calibrated angle frames defined in a DBC file.

The package holds the gateway service (systemd, Type=notify, watchdog), its
default configuration in /etc/anglegw, the DBC toolkit, the sensor
simulator, the EOL calibration and report commands, man pages, and the
Python package anglegw (numpy columns, Dask batch processing of logs).")
configure_file(debian/postinst ${CMAKE_CURRENT_BINARY_DIR}/debian/postinst COPYONLY)
configure_file(debian/prerm ${CMAKE_CURRENT_BINARY_DIR}/debian/prerm COPYONLY)
configure_file(debian/postrm ${CMAKE_CURRENT_BINARY_DIR}/debian/postrm COPYONLY)
configure_file(debian/conffiles ${CMAKE_CURRENT_BINARY_DIR}/debian/conffiles COPYONLY)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_BINARY_DIR}/debian/postinst ${CMAKE_CURRENT_BINARY_DIR}/debian/prerm
    ${CMAKE_CURRENT_BINARY_DIR}/debian/postrm ${CMAKE_CURRENT_BINARY_DIR}/debian/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Every component: the gateway (Unspecified) and, when built, the Python package (`python`,
# python/CMakeLists.txt: /usr/lib/python3/dist-packages/anglegw).
set(CPACK_INSTALL_CMAKE_PROJECTS "${CMAKE_BINARY_DIR};${PROJECT_NAME};ALL;/")
include(CPack)
