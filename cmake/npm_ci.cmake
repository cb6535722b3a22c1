# cmake -DNPM=... -DSOURCE=<repo>/web -DWEB=<build>/web -P npm_ci.cmake
# Installs three.js into WEB/node_modules with `npm ci` from SOURCE's package.json and
# package-lock.json (pinned versions), then writes WEB/npm-ci.stamp. Without the network (and
# without the packages in npm's cache) it warns and leaves no stamp, so that the next build tries
# again; the rest of lightbake builds, and `lightbake view` says what is missing.
file(MAKE_DIRECTORY ${WEB})
file(COPY ${SOURCE}/package.json ${SOURCE}/package-lock.json DESTINATION ${WEB})
execute_process(
  COMMAND ${NPM} ci --no-audit --no-fund --prefer-offline --fetch-retries=1 --prefix ${WEB}
  RESULT_VARIABLE result OUTPUT_FILE ${WEB}/npm-ci.log ERROR_FILE ${WEB}/npm-ci.log)
if(result EQUAL 0 AND EXISTS ${WEB}/node_modules/three/build/three.module.js)
  file(TOUCH ${WEB}/npm-ci.stamp)
else()
  file(REMOVE ${WEB}/npm-ci.stamp)
  message(WARNING "npm ci of three.js into ${WEB} failed (log: ${WEB}/npm-ci.log); "
                  "`lightbake view` needs it: build again with the network")
endif()
