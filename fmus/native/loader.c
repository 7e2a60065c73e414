/* The binary of a pantocat FMU: binaries/<platform>/<ModelIdentifier>.so.
 *
 * It holds no Python symbols, so that any FMI host can load it. At the first fmi2Instantiate it
 * makes the Python API reachable, then loads the implementation (bridge.c, compiled beside it as
 * <ModelIdentifier>_python.so) and forwards every FMI call to it:
 *   - in a Python host (fmpy, libcosimpy) the host's interpreter is used;
 *   - in any other host libpython is loaded with its symbols global, so that the extension
 *     modules the FMU imports (numpy, scipy) find them: PANTOCAT_PYTHON_LIB names the library,
 *     by default the one of the interpreter that built the FMU; PANTOCAT_PYTHON names the python
 *     whose environment is used (default: the one that built the FMU), and must be an executable
 *     file (a path, or a name found on PATH): Python started from a program that does not exist
 *     would silently find another installation.
 * Nothing needs LD_PRELOAD. Failures to load are logged through the host's logger.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmi2Functions.h"

#include "config.h" /* PANTOCAT_MODEL_IDENTIFIER, PANTOCAT_PYTHON_EXE, PANTOCAT_PYTHON_LIB */

#define FUNCTIONS(X)                                                                            \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment)          \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset)    \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal)            \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate)    \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)                     \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) X(fmi2SetRealInputDerivatives)     \
    X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus)              \
    X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define POINTER(name) static name##TYPE *p_##name;
FUNCTIONS(POINTER)

static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static int loaded = 0;

static void report(const fmi2CallbackFunctions *functions, fmi2String instance, const char *format, ...) {
    if (functions == NULL || functions->logger == NULL) return;
    char text[2048], escaped[4100];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    char *q = escaped;
    for (const char *p = text; *p; p++) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = '\0';
    functions->logger(functions->componentEnvironment, instance ? instance : "", fmi2Error, "logStatusError",
                      escaped);
}

/* Why `path` is no executable file (NULL: it is one). */
static const char *not_executable(const char *path) {
    struct stat st;
    if (stat(path, &st) != 0) return strerror(errno);
    if (!S_ISREG(st.st_mode)) return "not a file";
    if (access(path, X_OK) != 0) return "not executable";
    return NULL;
}

/* Why the python named `exe` cannot be used (NULL: it can): a path must be an executable file, a
 * bare name must be one on PATH (as Python itself would look it up). */
static const char *python_problem(const char *exe) {
    if (strchr(exe, '/') != NULL) return not_executable(exe);
    const char *path = getenv("PATH");
    char candidate[PATH_MAX];
    for (const char *p = path ? path : ""; *p;) {
        const char *end = strchr(p, ':');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        if (n > 0 && (size_t)snprintf(candidate, sizeof candidate, "%.*s/%s", (int)n, p, exe) < sizeof candidate &&
            not_executable(candidate) == NULL)
            return NULL;
        p += n + (end != NULL);
    }
    return "no executable of that name on PATH";
}

/* The Python of a host without one: PANTOCAT_PYTHON (default: the one that built the FMU) must
 * exist, else Python would start from whatever installation it finds instead. */
static int check_python(const fmi2CallbackFunctions *functions, fmi2String instance) {
    const char *exe = getenv("PANTOCAT_PYTHON");
    int given = exe != NULL && *exe != '\0';
    if (!given) exe = PANTOCAT_PYTHON_EXE;
    const char *problem = python_problem(exe);
    if (problem == NULL) return 1;
    if (given)
        report(functions, instance, "%s: PANTOCAT_PYTHON = %s: %s; set PANTOCAT_PYTHON to the python of an "
               "environment with numpy and scipy (and PANTOCAT_PYTHON_LIB to its libpython)",
               PANTOCAT_MODEL_IDENTIFIER, exe, problem);
    else
        report(functions, instance, "%s: the python it was built with, %s, cannot be used (%s); set "
               "PANTOCAT_PYTHON to the python of an environment with numpy and scipy (and PANTOCAT_PYTHON_LIB "
               "to its libpython)", PANTOCAT_MODEL_IDENTIFIER, exe, problem);
    return 0;
}

static int load(const fmi2CallbackFunctions *functions, fmi2String instance) {
    pthread_mutex_lock(&load_lock);
    if (loaded) {
        pthread_mutex_unlock(&load_lock);
        return 1;
    }
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        if (!check_python(functions, instance)) {
            pthread_mutex_unlock(&load_lock);
            return 0;
        }
        const char *lib = getenv("PANTOCAT_PYTHON_LIB");
        int given = lib != NULL && *lib != '\0';
        if (!given) lib = PANTOCAT_PYTHON_LIB;
        if (dlopen(lib, RTLD_NOW | RTLD_GLOBAL) == NULL) {
            report(functions, instance, "%s: cannot load the Python library %s%s (%s); set PANTOCAT_PYTHON_LIB "
                   "to the libpython of an environment with numpy and scipy, and PANTOCAT_PYTHON to its python",
                   PANTOCAT_MODEL_IDENTIFIER, given ? "PANTOCAT_PYTHON_LIB = " : "", lib, dlerror());
            pthread_mutex_unlock(&load_lock);
            return 0;
        }
    }
    Dl_info info;
    char path[PATH_MAX];
    if (dladdr((void *)&load, &info) == 0 || info.dli_fname == NULL || strrchr(info.dli_fname, '/') == NULL) {
        report(functions, instance, "%s: cannot find the folder of its own binary", PANTOCAT_MODEL_IDENTIFIER);
        pthread_mutex_unlock(&load_lock);
        return 0;
    }
    size_t folder = (size_t)(strrchr(info.dli_fname, '/') - info.dli_fname);
    snprintf(path, sizeof path, "%.*s/%s_python.so", (int)folder, info.dli_fname, PANTOCAT_MODEL_IDENTIFIER);
    void *bridge = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (bridge == NULL) {
        report(functions, instance, "%s: cannot load %s (%s)", PANTOCAT_MODEL_IDENTIFIER, path, dlerror());
        pthread_mutex_unlock(&load_lock);
        return 0;
    }
    int complete = 1;
#define RESOLVE(name)                                                         \
    p_##name = (name##TYPE *)dlsym(bridge, "pantocat_" #name);                  \
    if (p_##name == NULL) complete = 0;
    FUNCTIONS(RESOLVE)
    if (!complete) {
        report(functions, instance, "%s: %s lacks FMI functions", PANTOCAT_MODEL_IDENTIFIER, path);
        pthread_mutex_unlock(&load_lock);
        return 0;
    }
    loaded = 1;
    pthread_mutex_unlock(&load_lock);
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!load(functions, instanceName)) return NULL;
    return p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

void fmi2FreeInstance(fmi2Component c) {
    if (loaded) p_fmi2FreeInstance(c);
}

/* Every other call: fmi2Error until an instance exists (no component can be valid before). */
#define CALL(name, ...) return loaded ? p_##name(__VA_ARGS__) : fmi2Error

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    CALL(fmi2SetDebugLogging, c, on, n, categories);
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real start, fmi2Boolean sd,
                               fmi2Real stop) {
    CALL(fmi2SetupExperiment, c, td, tol, start, sd, stop);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALL(fmi2EnterInitializationMode, c); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CALL(fmi2ExitInitializationMode, c); }
fmi2Status fmi2Terminate(fmi2Component c) { CALL(fmi2Terminate, c); }
fmi2Status fmi2Reset(fmi2Component c) { CALL(fmi2Reset, c); }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    CALL(fmi2GetReal, c, vr, n, v);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    CALL(fmi2GetInteger, c, vr, n, v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    CALL(fmi2GetBoolean, c, vr, n, v);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    CALL(fmi2GetString, c, vr, n, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    CALL(fmi2SetReal, c, vr, n, v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    CALL(fmi2SetInteger, c, vr, n, v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    CALL(fmi2SetBoolean, c, vr, n, v);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    CALL(fmi2SetString, c, vr, n, v);
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { CALL(fmi2GetFMUstate, c, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { CALL(fmi2SetFMUstate, c, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { CALL(fmi2FreeFMUstate, c, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    CALL(fmi2SerializedFMUstateSize, c, s, size);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    CALL(fmi2SerializeFMUstate, c, s, bytes, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    CALL(fmi2DeSerializeFMUstate, c, bytes, size, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[],
                                        fmi2Real du[]) {
    CALL(fmi2GetDirectionalDerivative, c, u, nu, k, nk, dk, du);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    CALL(fmi2SetRealInputDerivatives, c, vr, n, order, v);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    CALL(fmi2GetRealOutputDerivatives, c, vr, n, order, v);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    CALL(fmi2DoStep, c, t, h, noPrior);
}
fmi2Status fmi2CancelStep(fmi2Component c) { CALL(fmi2CancelStep, c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { CALL(fmi2GetStatus, c, s, v); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    CALL(fmi2GetRealStatus, c, s, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    CALL(fmi2GetIntegerStatus, c, s, v);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    CALL(fmi2GetBooleanStatus, c, s, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    CALL(fmi2GetStringStatus, c, s, v);
}
