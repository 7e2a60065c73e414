/* The FMI 2.0 co-simulation interface of a pantocat FMU, implemented on its Python slave.
 *
 * Compiled by `python -m master build-fmus` into binaries/<platform>/<ModelIdentifier>_python.so,
 * loaded by the FMU's own library (loader.c) once the Python API is reachable. It replaces the
 * stock pythonfmu binary and keeps its Python contract (the Fmi2Slave class named by the model
 * identifier, in the module named by resources/slavemodule.txt), but:
 *   - every failure comes back through the status of the call that failed: an exception, a
 *     method returning False, or an error the slave logged during the call (fmi2Error; a refused
 *     step is fmi2Discard); the instance survives for fmi2Reset/fmi2Terminate/fmi2FreeInstance;
 *   - warnings and errors reach the host's logger whether logging is on or not (a NULL logger is
 *     allowed); debug messages follow fmi2SetDebugLogging;
 *   - calls are checked before they reach Python: unknown components, value references, types,
 *     NULL arrays, non-finite reals, the GUID, the call order of FMI 2.0, fixed parameters set
 *     after initialization, and FMU states that this model did not make;
 *   - the resource URI is fully percent-decoded (any folder name works), and the FMU's own
 *     resources folder is used when the host passes none or a wrong one;
 *   - a host without a Python interpreter gets one, started from the environment named by
 *     PANTOCAT_PYTHON (default: the interpreter that built the FMU).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi2TypesPlatform.h"
#include "fmi2FunctionTypes.h"

/* The FMI functions, exported under the names the loader looks up (every helper is static). */
#define fmi2Version "2.0"
#define fmi2GetTypesPlatform pantocat_fmi2GetTypesPlatform
#define fmi2GetVersion pantocat_fmi2GetVersion
#define fmi2SetDebugLogging pantocat_fmi2SetDebugLogging
#define fmi2Instantiate pantocat_fmi2Instantiate
#define fmi2FreeInstance pantocat_fmi2FreeInstance
#define fmi2SetupExperiment pantocat_fmi2SetupExperiment
#define fmi2EnterInitializationMode pantocat_fmi2EnterInitializationMode
#define fmi2ExitInitializationMode pantocat_fmi2ExitInitializationMode
#define fmi2Terminate pantocat_fmi2Terminate
#define fmi2Reset pantocat_fmi2Reset
#define fmi2GetReal pantocat_fmi2GetReal
#define fmi2GetInteger pantocat_fmi2GetInteger
#define fmi2GetBoolean pantocat_fmi2GetBoolean
#define fmi2GetString pantocat_fmi2GetString
#define fmi2SetReal pantocat_fmi2SetReal
#define fmi2SetInteger pantocat_fmi2SetInteger
#define fmi2SetBoolean pantocat_fmi2SetBoolean
#define fmi2SetString pantocat_fmi2SetString
#define fmi2GetFMUstate pantocat_fmi2GetFMUstate
#define fmi2SetFMUstate pantocat_fmi2SetFMUstate
#define fmi2FreeFMUstate pantocat_fmi2FreeFMUstate
#define fmi2SerializedFMUstateSize pantocat_fmi2SerializedFMUstateSize
#define fmi2SerializeFMUstate pantocat_fmi2SerializeFMUstate
#define fmi2DeSerializeFMUstate pantocat_fmi2DeSerializeFMUstate
#define fmi2GetDirectionalDerivative pantocat_fmi2GetDirectionalDerivative
#define fmi2SetRealInputDerivatives pantocat_fmi2SetRealInputDerivatives
#define fmi2GetRealOutputDerivatives pantocat_fmi2GetRealOutputDerivatives
#define fmi2DoStep pantocat_fmi2DoStep
#define fmi2CancelStep pantocat_fmi2CancelStep
#define fmi2GetStatus pantocat_fmi2GetStatus
#define fmi2GetRealStatus pantocat_fmi2GetRealStatus
#define fmi2GetIntegerStatus pantocat_fmi2GetIntegerStatus
#define fmi2GetBooleanStatus pantocat_fmi2GetBooleanStatus
#define fmi2GetStringStatus pantocat_fmi2GetStringStatus

#include "config.h" /* PANTOCAT_GUID, PANTOCAT_MODEL_IDENTIFIER, PANTOCAT_PYTHON_EXE */

enum Mode { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED, FAILED, N_MODES };
static const char *MODE_NAMES[] = {"instantiated", "in initialization mode", "initialized",
                                   "terminated", "failed"};

enum { T_REAL = 'R', T_INTEGER = 'I', T_BOOLEAN = 'B', T_STRING = 'S', T_OTHER = '?' };

typedef struct State {
    unsigned magic;
    PyObject *object;      /* what the slave's _get_fmu_state returned */
    int mode;              /* the instance's mode when it was saved (enum Mode) */
    struct State *next;
} State;

typedef struct Instance {
    unsigned magic;
    struct Instance *next;
    char *name;
    char *resources;
    int visible;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    enum Mode mode;
    PyObject *slave;
    size_t nvars;
    char *types;           /* T_* per value reference */
    unsigned char *after_init; /* settable once initialized: inputs and tunable parameters */
    char **names;
    double time;
    double last_successful;
    int discarded;
    char **strings;        /* what fmi2GetString returned last (valid until the next call) */
    size_t nstrings;
    State *states;
} Instance;

#define INSTANCE_MAGIC 0x50434931u /* "PCI1" */
#define STATE_MAGIC 0x50435331u    /* "PCS1" */
static const char STATE_HEADER[8] = {'P', 'C', 'F', 'M', 'U', 'S', 'T', '1'};
#define STATE_HEADER_SIZE (sizeof(STATE_HEADER) + sizeof(PANTOCAT_GUID) + 1) /* + the mode byte */

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static Instance *registry = NULL;

/* ---------------------------------------------------------------- logging */

static void emit(Instance *c, fmi2Status status, const char *category, const char *text) {
    if (c == NULL || c->logger == NULL) return;
    if (status < fmi2Warning && !c->logging_on) return;
    /* the text is passed as the format: hosts that format it see each '%' once */
    size_t n = strlen(text), extra = 0;
    for (size_t i = 0; i < n; i++) extra += text[i] == '%';
    char *format = malloc(n + extra + 1);
    if (format == NULL) return;
    char *p = format;
    for (size_t i = 0; i < n; i++) {
        *p++ = text[i];
        if (text[i] == '%') *p++ = '%';
    }
    *p = '\0';
    c->logger(c->env, c->name ? c->name : "", status, category, format);
    free(format);
}

static void logf_(Instance *c, fmi2Status status, const char *format, ...) {
    char text[2048];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    const char *category = status >= fmi2Error ? "logStatusError"
                         : status == fmi2Warning ? "logStatusWarning" : "logAll";
    emit(c, status, category, text);
}

/* Forward the slave's queued log messages; returns the worst status among them. GIL held. */
static fmi2Status drain_log(Instance *c) {
    fmi2Status worst = fmi2OK;
    if (c->slave == NULL) return worst;
    PyObject *queue = PyObject_GetAttrString(c->slave, "log_queue");
    if (queue == NULL) {
        PyErr_Clear();
        return worst;
    }
    if (PyList_Check(queue)) {
        Py_ssize_t n = PyList_GET_SIZE(queue);
        for (Py_ssize_t i = 0; i < n; i++) {
            PyObject *msg = PyList_GET_ITEM(queue, i);
            long status = fmi2OK;
            const char *category = "logAll", *text = "";
            PyObject *s = PyObject_GetAttrString(msg, "status");
            PyObject *cat = PyObject_GetAttrString(msg, "category");
            PyObject *txt = PyObject_GetAttrString(msg, "msg");
            PyObject *txt_str = txt ? PyObject_Str(txt) : NULL;
            if (s) status = PyLong_AsLong(s);
            if (status < fmi2OK || status > fmi2Pending) status = fmi2Error;
            if (cat && PyUnicode_Check(cat)) category = PyUnicode_AsUTF8(cat);
            if (txt_str) text = PyUnicode_AsUTF8(txt_str);
            if (category == NULL) category = "logAll";
            if (text == NULL) text = "(a message that is not text)";
            PyErr_Clear();
            if (status > worst && status != fmi2Pending) worst = (fmi2Status)status;
            emit(c, (fmi2Status)status, category, text);
            Py_XDECREF(s);
            Py_XDECREF(cat);
            Py_XDECREF(txt);
            Py_XDECREF(txt_str);
        }
        if (n > 0) PyList_SetSlice(queue, 0, n, NULL);
    }
    Py_DECREF(queue);
    PyErr_Clear();
    return worst;
}

/* Log the pending Python exception (type, message and the innermost frames) and clear it. */
static void log_exception(Instance *c, const char *what) {
    PyObject *type, *value, *tb;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    PyObject *text = NULL;
    PyObject *traceback = PyImport_ImportModule("traceback");
    if (traceback != NULL && value != NULL) {
        /* "WHAT failed: Type: message", then the traceback: the reason comes first */
        PyObject *head = PyObject_CallMethod(traceback, "format_exception_only", "OO", type ? type : Py_None, value);
        PyObject *lines = PyObject_CallMethod(traceback, "format_exception", "OOO", type ? type : Py_None, value,
                                              tb ? tb : Py_None);
        PyObject *empty = PyUnicode_FromString("");
        PyObject *a = (head && empty) ? PyUnicode_Join(empty, head) : NULL;
        PyObject *b = (lines && empty) ? PyUnicode_Join(empty, lines) : NULL;
        if (a != NULL) text = b ? PyUnicode_FromFormat("%s failed: %U\n%U", what, a, b)
                                : PyUnicode_FromFormat("%s failed: %U", what, a);
        Py_XDECREF(a);
        Py_XDECREF(b);
        Py_XDECREF(empty);
        Py_XDECREF(head);
        Py_XDECREF(lines);
    }
    PyErr_Clear();
    const char *utf8 = text ? PyUnicode_AsUTF8(text) : NULL;
    PyErr_Clear();
    if (utf8 != NULL) emit(c, fmi2Error, "logStatusError", utf8);
    else logf_(c, fmi2Error, "%s failed: an exception that could not be shown", what);
    Py_XDECREF(text);
    Py_XDECREF(traceback);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
}

/* ------------------------------------------------------------- registry */

static int registered(Instance *c) {
    int found = 0;
    pthread_mutex_lock(&registry_lock);
    for (Instance *i = registry; i != NULL; i = i->next)
        if (i == c) { found = 1; break; }
    pthread_mutex_unlock(&registry_lock);
    return found && c->magic == INSTANCE_MAGIC;
}

static void enroll(Instance *c) {
    pthread_mutex_lock(&registry_lock);
    c->next = registry;
    registry = c;
    pthread_mutex_unlock(&registry_lock);
}

static void withdraw(Instance *c) {
    pthread_mutex_lock(&registry_lock);
    for (Instance **p = &registry; *p != NULL; p = &(*p)->next)
        if (*p == c) { *p = c->next; break; }
    pthread_mutex_unlock(&registry_lock);
}

/* The state among this model's live states (any instance), or NULL. Registry lock held by caller. */
static State *find_state(void *pointer) {
    for (Instance *i = registry; i != NULL; i = i->next)
        for (State *s = i->states; s != NULL; s = s->next)
            if ((void *)s == pointer) return s;
    return NULL;
}

static State **state_slot(Instance *c, State *state) {
    for (State **p = &c->states; *p != NULL; p = &(*p)->next)
        if (*p == state) return p;
    return NULL;
}

#define COMPONENT(c, comp)                                   \
    Instance *c = (Instance *)(comp);                        \
    if (!registered(c)) return fmi2Error;

static int in_mode(Instance *c, const char *call, int allowed) {
    if (allowed & (1 << c->mode)) return 1;
    logf_(c, fmi2Error, "%s: not allowed when the instance is %s", call, MODE_NAMES[c->mode]);
    return 0;
}
#define M(m) (1 << (m))

/* ------------------------------------------------------------- Python */

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_failed = 0; /* a start that failed is not retried on a half-made interpreter */

static int ensure_python(const fmi2CallbackFunctions *functions, fmi2String name) {
    pthread_mutex_lock(&python_lock);
    if (Py_IsInitialized() && !python_failed) {
        pthread_mutex_unlock(&python_lock);
        return 1;
    }
    const char *exe = getenv("PANTOCAT_PYTHON");
    if (exe == NULL || *exe == '\0') exe = PANTOCAT_PYTHON_EXE;
    PyStatus status = PyStatus_Error("an earlier attempt to start Python failed");
    if (!python_failed) {
        PyConfig config;
        PyConfig_InitPythonConfig(&config);
        config.install_signal_handlers = 0;
        config.parse_argv = 0;
        status = PyConfig_SetBytesString(&config, &config.program_name, exe);
        if (!PyStatus_Exception(status)) status = Py_InitializeFromConfig(&config);
        PyConfig_Clear(&config);
    }
    if (PyStatus_Exception(status)) {
        python_failed = 1;
        pthread_mutex_unlock(&python_lock);
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "could not start Python from %s (%s); set PANTOCAT_PYTHON to the python "
                              "of an environment with numpy and scipy",
                              exe, status.err_msg ? status.err_msg : "no reason given");
        return 0;
    }
    PyEval_SaveThread(); /* every call takes the GIL itself */
    pthread_mutex_unlock(&python_lock);
    return 1;
}

/* Percent-decode a file: URI (file:///p, file:/p, file://localhost/p) or take a plain path. */
static char *uri_to_path(const char *uri) {
    if (uri == NULL || *uri == '\0') return NULL;
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else if (strncmp(p, "file:", 5) == 0) return NULL;
    char *out = malloc(strlen(p) + 1), *q = out;
    if (out == NULL) return NULL;
    for (; *p; p++) {
        if (*p == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end == '\0' && v > 0) { *q++ = (char)v; p += 2; continue; }
        }
        *q++ = *p;
    }
    *q = '\0';
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return out;
}

static int is_resources(const char *dir) {
    if (dir == NULL) return 0;
    char path[PATH_MAX];
    struct stat st;
    snprintf(path, sizeof path, "%s/slavemodule.txt", dir);
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* This library's own resources folder: <fmu>/binaries/<platform>/lib.so -> <fmu>/resources */
static char *own_resources(void) {
    Dl_info info;
    if (dladdr((void *)&own_resources, &info) == 0 || info.dli_fname == NULL) return NULL;
    char lib[PATH_MAX];
    if (realpath(info.dli_fname, lib) == NULL) return NULL;
    for (int up = 0; up < 3; up++) {
        char *slash = strrchr(lib, '/');
        if (slash == NULL) return NULL;
        *slash = '\0';
    }
    size_t n = strlen(lib) + sizeof "/resources";
    char *out = malloc(n);
    if (out) snprintf(out, n, "%s/resources", lib);
    return out;
}

static char *read_module_name(const char *resources) {
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/slavemodule.txt", resources);
    FILE *f = fopen(path, "r");
    if (f == NULL) return NULL;
    char buf[256] = {0};
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    while (n > 0 && (buf[n - 1] == '\n' || buf[n - 1] == '\r' || buf[n - 1] == ' ')) buf[--n] = '\0';
    return n > 0 ? strdup(buf) : NULL;
}

/* Call slave.method(*args) (args: a new reference or NULL); returns a new reference or NULL with
 * the exception logged. */
static PyObject *call_method(Instance *c, const char *method, PyObject *args) {
    PyObject *fn = PyObject_GetAttrString(c->slave, method);
    PyObject *result = NULL;
    if (fn != NULL) {
        result = PyObject_CallObject(fn, args);
        Py_DECREF(fn);
    }
    Py_XDECREF(args);
    if (result == NULL) log_exception(c, method);
    return result;
}

/* A call's status: an exception is fmi2Error, so is a False result (fmi2Discard for doStep), a
 * status the method returned as a number, and an error the slave logged during the call. */
static fmi2Status outcome(Instance *c, PyObject *result, fmi2Status on_false) {
    fmi2Status logged = drain_log(c);
    fmi2Status status = fmi2OK;
    if (result == NULL) status = fmi2Error;
    else if (result == Py_False) status = on_false;
    else if (PyLong_Check(result) && !PyBool_Check(result)) {
        /* a status returned as a number (fmi2Error for a step that can never succeed) */
        long value = PyLong_AsLong(result);
        PyErr_Clear();
        status = value >= fmi2OK && value <= fmi2Error ? (fmi2Status)value : fmi2Error;
    }
    Py_XDECREF(result);
    if (logged > status && !(status == fmi2Discard && logged == fmi2Error)) status = logged;
    if (status == fmi2Fatal) status = fmi2Error; /* the instance is still whole */
    return status;
}

static PyObject *variable_class(const char *name) {
    PyObject *module = PyImport_ImportModule("pythonfmu.variables");
    if (module == NULL) return NULL;
    PyObject *cls = PyObject_GetAttrString(module, name);
    Py_DECREF(module);
    return cls;
}

static int enum_name_is(PyObject *var, const char *attr, const char *expected) {
    PyObject *e = PyObject_GetAttrString(var, attr);
    int same = 0;
    if (e != NULL) {
        PyObject *name = PyObject_GetAttrString(e, "name");
        const char *s = name && PyUnicode_Check(name) ? PyUnicode_AsUTF8(name) : NULL;
        same = s != NULL && strcmp(s, expected) == 0;
        Py_XDECREF(name);
        Py_DECREF(e);
    }
    PyErr_Clear();
    return same;
}

static void free_tables(Instance *c) {
    if (c->names)
        for (size_t i = 0; i < c->nvars; i++) free(c->names[i]);
    free(c->names);
    free(c->types);
    free(c->after_init);
    c->names = NULL;
    c->types = NULL;
    c->after_init = NULL;
    c->nvars = 0;
}

/* The slave's variables by value reference: type, name, settable once initialized. */
static int read_variables(Instance *c) {
    free_tables(c);
    PyObject *vars = PyObject_GetAttrString(c->slave, "vars");
    if (vars == NULL) return 0;
    const char *kinds[] = {"Real", "Integer", "Boolean", "String"};
    const char codes[] = {T_REAL, T_INTEGER, T_BOOLEAN, T_STRING};
    PyObject *classes[4] = {NULL};
    for (int k = 0; k < 4; k++) classes[k] = variable_class(kinds[k]);
    Py_ssize_t n = PyMapping_Size(vars);
    int ok = n >= 0;
    if (ok) {
        c->nvars = (size_t)n;
        c->types = calloc(n + 1, 1);
        c->after_init = calloc(n + 1, 1);
        c->names = calloc(n + 1, sizeof(char *));
        ok = c->types && c->after_init && c->names;
    }
    for (Py_ssize_t vr = 0; ok && vr < n; vr++) {
        PyObject *key = PyLong_FromSsize_t(vr);
        PyObject *var = key ? PyObject_GetItem(vars, key) : NULL;
        Py_XDECREF(key);
        c->types[vr] = T_OTHER;
        if (var == NULL) { PyErr_Clear(); continue; }   /* a gap: refused as unknown */
        for (int k = 0; k < 4; k++)
            if (classes[k] && PyObject_IsInstance(var, classes[k]) == 1) c->types[vr] = codes[k];
        c->after_init[vr] = enum_name_is(var, "causality", "input") ||
                            (enum_name_is(var, "causality", "parameter") &&
                             enum_name_is(var, "variability", "tunable"));
        PyObject *name = PyObject_GetAttrString(var, "name");
        const char *s = name && PyUnicode_Check(name) ? PyUnicode_AsUTF8(name) : NULL;
        c->names[vr] = strdup(s ? s : "?");
        Py_XDECREF(name);
        Py_DECREF(var);
        PyErr_Clear();
    }
    for (int k = 0; k < 4; k++) Py_XDECREF(classes[k]);
    Py_DECREF(vars);
    PyErr_Clear();
    return ok;
}

/* Modules whose folder is gone: hosts extract each instance to a new folder and remove it when the
 * instance is freed, so what an earlier instance imported from there is forgotten, and imported
 * again from this instance's resources (a lazy import from a removed folder would fail). A module
 * imported from a zip archive keeps its entry (its folder is the archive, which exists). */
static const char FORGET_REMOVED[] =
    "import os as _os, sys as _sys\n"
    "for _name, _module in list(_sys.modules.items()):\n"
    "    _file = getattr(_module, '__file__', None)\n"
    "    if isinstance(_file, str) and _os.path.isabs(_file) and not _os.path.exists(_os.path.dirname(_file)):\n"
    "        del _sys.modules[_name]\n";

static void forget_removed_modules(Instance *c) {
    PyObject *globals = PyDict_New();
    PyObject *builtins = PyEval_GetBuiltins(); /* borrowed */
    PyObject *result = NULL;
    if (globals && builtins && PyDict_SetItemString(globals, "__builtins__", builtins) == 0)
        result = PyRun_String(FORGET_REMOVED, Py_file_input, globals, globals);
    if (result == NULL) log_exception(c, "forgetting modules of removed folders");
    Py_XDECREF(result);
    Py_XDECREF(globals);
}

static PyObject *make_slave(Instance *c) {
    forget_removed_modules(c);
    PyObject *sys_path = PySys_GetObject("path"); /* borrowed */
    PyObject *dir = PyUnicode_DecodeFSDefault(c->resources);
    if (sys_path && dir && PySequence_Contains(sys_path, dir) == 0) PyList_Insert(sys_path, 0, dir);
    Py_XDECREF(dir);
    char *module_name = read_module_name(c->resources);
    if (module_name == NULL) {
        logf_(c, fmi2Error, "%s/slavemodule.txt cannot be read", c->resources);
        return NULL;
    }
    PyObject *module = PyImport_ImportModule(module_name);
    if (module == NULL) {
        log_exception(c, "importing the FMU's Python module");
        free(module_name);
        return NULL;
    }
    free(module_name);
    PyObject *cls = PyObject_GetAttrString(module, PANTOCAT_MODEL_IDENTIFIER);
    Py_DECREF(module);
    if (cls == NULL) {
        log_exception(c, "finding the slave class " PANTOCAT_MODEL_IDENTIFIER);
        return NULL;
    }
    PyObject *args = PyTuple_New(0);
    PyObject *kwargs = Py_BuildValue("{s:N,s:N,s:O}", "instance_name",
                                     PyUnicode_DecodeUTF8(c->name, (Py_ssize_t)strlen(c->name), "surrogateescape"),
                                     "resources", PyUnicode_DecodeFSDefault(c->resources), "visible",
                                     c->visible ? Py_True : Py_False);
    PyObject *slave = (args && kwargs) ? PyObject_Call(cls, args, kwargs) : NULL;
    Py_XDECREF(args);
    Py_XDECREF(kwargs);
    Py_DECREF(cls);
    if (slave == NULL) log_exception(c, "creating the slave " PANTOCAT_MODEL_IDENTIFIER);
    return slave;
}

static void free_strings(Instance *c) {
    for (size_t i = 0; i < c->nstrings; i++) free(c->strings[i]);
    free(c->strings);
    c->strings = NULL;
    c->nstrings = 0;
}

static void free_instance(Instance *c) {
    free_tables(c);
    free_strings(c);
    free(c->name);
    free(c->resources);
    c->magic = 0;
    free(c);
}

/* ------------------------------------------------------------- FMI: common */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    COMPONENT(c, comp);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (functions == NULL) return NULL;
    Instance *c = calloc(1, sizeof(Instance));
    if (c == NULL) return NULL;
    c->magic = INSTANCE_MAGIC;
    c->name = strdup(instanceName ? instanceName : "");
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->logging_on = loggingOn ? 1 : 0;
    c->visible = visible ? 1 : 0;
    if (fmuType != fmi2CoSimulation) {
        logf_(c, fmi2Error, "%s is a co-simulation FMU; it cannot be instantiated for model exchange",
              PANTOCAT_MODEL_IDENTIFIER);
        free_instance(c);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, PANTOCAT_GUID) != 0) {
        logf_(c, fmi2Error, "GUID %s does not match this FMU's %s: the model description and the "
              "binary are of different builds", fmuGUID ? fmuGUID : "(none)", PANTOCAT_GUID);
        free_instance(c);
        return NULL;
    }
    c->resources = uri_to_path(fmuResourceLocation);
    if (!is_resources(c->resources)) {
        char *own = own_resources();
        if (is_resources(own)) {
            if (fmuResourceLocation != NULL && *fmuResourceLocation)
                logf_(c, fmi2Warning, "resource location %s holds no FMU resources; using %s",
                      fmuResourceLocation, own);
            free(c->resources);
            c->resources = own;
        } else {
            logf_(c, fmi2Error, "no FMU resources at %s (nor at %s)",
                  fmuResourceLocation ? fmuResourceLocation : "(none given)", own ? own : "(unknown)");
            free(own);
            free_instance(c);
            return NULL;
        }
    }
    if (!ensure_python(functions, c->name)) {
        free_instance(c);
        return NULL;
    }
    char built[16];
    snprintf(built, sizeof built, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    if (strncmp(Py_GetVersion(), built, strlen(built)) != 0) {   /* the C API differs between versions */
        logf_(c, fmi2Error, "%s was built for Python %d.%d; this process runs Python %.20s: build the FMUs "
              "with this Python (python -m master build-fmus)", PANTOCAT_MODEL_IDENTIFIER, PY_MAJOR_VERSION,
              PY_MINOR_VERSION, Py_GetVersion());
        free_instance(c);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    c->slave = make_slave(c);
    int ok = c->slave != NULL && read_variables(c);
    if (c->slave != NULL) drain_log(c);
    if (!ok) {
        Py_XDECREF(c->slave);
        c->slave = NULL;
    }
    PyGILState_Release(gil);
    if (!ok) {
        free_instance(c);
        return NULL;
    }
    c->mode = INSTANTIATED;
    enroll(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!registered(c)) return;
    withdraw(c);
    PyGILState_STATE gil = PyGILState_Ensure();
    pthread_mutex_lock(&registry_lock);
    State *s = c->states;
    c->states = NULL;
    pthread_mutex_unlock(&registry_lock);
    while (s != NULL) {
        State *next = s->next;
        Py_XDECREF(s->object);
        s->magic = 0;
        free(s);
        s = next;
    }
    drain_log(c);
    Py_XDECREF(c->slave);
    c->slave = NULL;
    PyGILState_Release(gil);
    free_instance(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    COMPONENT(c, comp);
    if (!in_mode(c, "fmi2SetupExperiment", M(INSTANTIATED))) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *args = Py_BuildValue("(dNN)", startTime,
                                   stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None),
                                   toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None));
    fmi2Status status = outcome(c, call_method(c, "setup_experiment", args), fmi2Error);
    PyGILState_Release(gil);
    c->time = c->last_successful = startTime;
    return status;
}

/* A call without arguments, allowed in the modes `allowed`, that moves the instance to `next`, or to
 * `failed` when it fails. */
static fmi2Status transition(fmi2Component comp, const char *call, int allowed, const char *method,
                             enum Mode next, enum Mode failed) {
    COMPONENT(c, comp);
    if (!in_mode(c, call, allowed)) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status status = outcome(c, call_method(c, method, NULL), fmi2Error);
    PyGILState_Release(gil);
    c->mode = status <= fmi2Warning ? next : failed;
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    return transition(comp, "fmi2EnterInitializationMode", M(INSTANTIATED), "enter_initialization_mode",
                      INITIALIZATION, FAILED);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    return transition(comp, "fmi2ExitInitializationMode", M(INITIALIZATION), "exit_initialization_mode",
                      STEPPING, FAILED);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    return transition(comp, "fmi2Terminate", M(INSTANTIATED) | M(INITIALIZATION) | M(STEPPING) | M(FAILED),
                      "terminate", TERMINATED, TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component comp) {
    COMPONENT(c, comp);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *fresh = make_slave(c);
    fmi2Status status = fmi2Error;
    if (fresh != NULL) {
        drain_log(c);
        PyObject *old = c->slave;
        c->slave = fresh;
        Py_XDECREF(old);
        status = read_variables(c) ? fmi2OK : fmi2Error;
        drain_log(c);
    }
    PyGILState_Release(gil);
    if (status == fmi2OK) {
        c->mode = INSTANTIATED;
        c->discarded = 0;
        c->time = c->last_successful = 0.0;
    } else {
        c->mode = FAILED;
    }
    return status;
}

/* ------------------------------------------------------------- FMI: values */

static int check_refs(Instance *c, const char *call, const fmi2ValueReference vr[], size_t nvr,
                      const void *values, char type, int setting) {
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        logf_(c, fmi2Error, "%s: NULL value reference or value array for %zu values", call, nvr);
        return 0;
    }
    if (!in_mode(c, call, setting ? M(INSTANTIATED) | M(INITIALIZATION) | M(STEPPING)
                                  : M(INSTANTIATED) | M(INITIALIZATION) | M(STEPPING) | M(TERMINATED) | M(FAILED)))
        return 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= c->nvars || c->types[vr[i]] == T_OTHER) {
            logf_(c, fmi2Error, "%s: unknown value reference %u (this FMU has 0 to %zu)", call, vr[i],
                  c->nvars ? c->nvars - 1 : 0);
            return 0;
        }
        if (c->types[vr[i]] != type) {
            logf_(c, fmi2Error, "%s: variable %s (value reference %u) is not of this type", call,
                  c->names[vr[i]], vr[i]);
            return 0;
        }
        if (setting && c->mode == STEPPING && !c->after_init[vr[i]]) {
            logf_(c, fmi2Error, "%s: variable %s (value reference %u) is not an input or a tunable "
                  "parameter: it cannot be set after initialization", call, c->names[vr[i]], vr[i]);
            return 0;
        }
    }
    return 1;
}

static PyObject *ref_list(const fmi2ValueReference vr[], size_t nvr) {
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    if (list == NULL) return NULL;
    for (size_t i = 0; i < nvr; i++) PyList_SET_ITEM(list, i, PyLong_FromUnsignedLong(vr[i]));
    return list;
}

/* Get: slave.get_<kind>(refs) -> sequence, each item converted by `store`. */
typedef int (*Store)(Instance *c, PyObject *item, size_t i, void *values);

static fmi2Status get_values(Instance *c, const char *call, const char *method, const fmi2ValueReference vr[],
                             size_t nvr, void *values, char type, Store store) {
    if (!check_refs(c, call, vr, nvr, values, type, 0)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *args = Py_BuildValue("(N)", ref_list(vr, nvr));
    PyObject *result = call_method(c, method, args);
    int ok = result != NULL;
    if (ok) {
        PyObject *seq = PySequence_Fast(result, "the getter did not return a sequence");
        ok = seq != NULL && PySequence_Fast_GET_SIZE(seq) == (Py_ssize_t)nvr;
        for (size_t i = 0; ok && i < nvr; i++) ok = store(c, PySequence_Fast_GET_ITEM(seq, i), i, values);
        if (!ok) {
            if (PyErr_Occurred()) log_exception(c, call);
            else logf_(c, fmi2Error, "%s: the slave returned the wrong number of values", call);
        }
        Py_XDECREF(seq);
    }
    fmi2Status status = outcome(c, result, fmi2Error);
    PyGILState_Release(gil);
    return ok ? status : fmi2Error;
}

static int store_real(Instance *c, PyObject *item, size_t i, void *values) {
    (void)c;
    double v = PyFloat_AsDouble(item);
    ((fmi2Real *)values)[i] = v;
    return !(v == -1.0 && PyErr_Occurred());
}

static int store_integer(Instance *c, PyObject *item, size_t i, void *values) {
    (void)c;
    long v = PyLong_AsLong(item);
    if (v == -1 && PyErr_Occurred()) return 0;
    if (v < INT_MIN || v > INT_MAX) {
        PyErr_SetString(PyExc_OverflowError, "an Integer value out of the 32-bit range");
        return 0;
    }
    ((fmi2Integer *)values)[i] = (fmi2Integer)v;
    return 1;
}

static int store_boolean(Instance *c, PyObject *item, size_t i, void *values) {
    (void)c;
    int v = PyObject_IsTrue(item);
    ((fmi2Boolean *)values)[i] = v > 0 ? fmi2True : fmi2False;
    return v >= 0;
}

static int store_string(Instance *c, PyObject *item, size_t i, void *values) {
    PyObject *s = PyObject_Str(item);
    const char *utf8 = s ? PyUnicode_AsUTF8(s) : NULL;
    int ok = utf8 != NULL;
    if (ok) {
        c->strings[i] = strdup(utf8);
        ((fmi2String *)values)[i] = c->strings[i];
        ok = c->strings[i] != NULL;
    }
    Py_XDECREF(s);
    return ok;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    COMPONENT(c, comp);
    return get_values(c, "fmi2GetReal", "get_real", vr, nvr, value, T_REAL, store_real);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    COMPONENT(c, comp);
    return get_values(c, "fmi2GetInteger", "get_integer", vr, nvr, value, T_INTEGER, store_integer);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    COMPONENT(c, comp);
    return get_values(c, "fmi2GetBoolean", "get_boolean", vr, nvr, value, T_BOOLEAN, store_boolean);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    COMPONENT(c, comp);
    free_strings(c);
    if (nvr > 0) {
        c->strings = calloc(nvr, sizeof(char *));
        if (c->strings == NULL) return fmi2Error;
        c->nstrings = nvr;
    }
    return get_values(c, "fmi2GetString", "get_string", vr, nvr, (void *)value, T_STRING, store_string);
}

/* Set: slave.set_<kind>(refs, values) with values built by `build`. */
typedef PyObject *(*Build)(Instance *c, const void *values, size_t i);

static fmi2Status set_values(Instance *c, const char *call, const char *method, const fmi2ValueReference vr[],
                             size_t nvr, const void *values, char type, Build build) {
    if (!check_refs(c, call, vr, nvr, values, type, 1)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    int ok = list != NULL;
    for (size_t i = 0; ok && i < nvr; i++) {
        PyObject *item = build(c, values, i);
        if (item == NULL) {
            if (PyErr_Occurred()) log_exception(c, call);
            else logf_(c, fmi2Error, "%s: variable %s (value reference %u) cannot take this value", call,
                       c->names[vr[i]], vr[i]);
            ok = 0;
            break;
        }
        PyList_SET_ITEM(list, i, item);
    }
    fmi2Status status = fmi2Error;
    if (ok) status = outcome(c, call_method(c, method, Py_BuildValue("(NO)", ref_list(vr, nvr), list)), fmi2Error);
    Py_XDECREF(list);
    PyGILState_Release(gil);
    return status;
}

static PyObject *build_real(Instance *c, const void *values, size_t i) {
    (void)c;
    double v = ((const fmi2Real *)values)[i];
    return isfinite(v) ? PyFloat_FromDouble(v) : NULL; /* NaN and infinities are refused */
}

static PyObject *build_integer(Instance *c, const void *values, size_t i) {
    (void)c;
    return PyLong_FromLong(((const fmi2Integer *)values)[i]);
}

static PyObject *build_boolean(Instance *c, const void *values, size_t i) {
    (void)c;
    return PyBool_FromLong(((const fmi2Boolean *)values)[i] != fmi2False);
}

static PyObject *build_string(Instance *c, const void *values, size_t i) {
    (void)c;
    const char *s = ((const fmi2String *)values)[i];
    return s ? PyUnicode_DecodeUTF8(s, (Py_ssize_t)strlen(s), "strict") : NULL;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    COMPONENT(c, comp);
    return set_values(c, "fmi2SetReal", "set_real", vr, nvr, value, T_REAL, build_real);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    COMPONENT(c, comp);
    return set_values(c, "fmi2SetInteger", "set_integer", vr, nvr, value, T_INTEGER, build_integer);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    COMPONENT(c, comp);
    return set_values(c, "fmi2SetBoolean", "set_boolean", vr, nvr, value, T_BOOLEAN, build_boolean);
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    COMPONENT(c, comp);
    return set_values(c, "fmi2SetString", "set_string", vr, nvr, (const void *)value, T_STRING, build_string);
}

/* ------------------------------------------------------------- FMI: state */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    COMPONENT(c, comp);
    if (FMUstate == NULL) {
        logf_(c, fmi2Error, "fmi2GetFMUstate: NULL state pointer");
        return fmi2Error;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *object = call_method(c, "_get_fmu_state", NULL);
    PyObject *kept = object;
    Py_XINCREF(kept);
    fmi2Status status = outcome(c, object, fmi2Error);
    if (status > fmi2Warning || kept == NULL) {
        Py_XDECREF(kept);
        PyGILState_Release(gil);
        return fmi2Error;
    }
    pthread_mutex_lock(&registry_lock);
    State *s = *FMUstate ? find_state(*FMUstate) : NULL;
    if (s != NULL && state_slot(c, s) != NULL) {   /* update one of this instance's states */
        PyObject *old = s->object;
        s->object = kept;
        s->mode = c->mode;
        pthread_mutex_unlock(&registry_lock);
        Py_XDECREF(old);
    } else {
        s = calloc(1, sizeof(State));
        if (s != NULL) {
            s->magic = STATE_MAGIC;
            s->object = kept;
            s->mode = c->mode;
            s->next = c->states;
            c->states = s;
            *FMUstate = s;
        }
        pthread_mutex_unlock(&registry_lock);
        if (s == NULL) {
            Py_DECREF(kept);
            status = fmi2Error;
        }
    }
    PyGILState_Release(gil);
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    COMPONENT(c, comp);
    if (!in_mode(c, "fmi2SetFMUstate",
                 M(INSTANTIATED) | M(INITIALIZATION) | M(STEPPING) | M(TERMINATED) | M(FAILED)))
        return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    pthread_mutex_lock(&registry_lock);
    State *s = find_state(FMUstate);
    PyObject *object = s ? s->object : NULL;
    int mode = s ? s->mode : FAILED;
    Py_XINCREF(object);                 /* under the lock: another thread may free the state next */
    pthread_mutex_unlock(&registry_lock);
    if (object == NULL) {
        PyGILState_Release(gil);
        logf_(c, fmi2Error, "fmi2SetFMUstate: %p is not an FMU state of %s", FMUstate, PANTOCAT_MODEL_IDENTIFIER);
        return fmi2Error;
    }
    fmi2Status status = outcome(c, call_method(c, "_set_fmu_state", Py_BuildValue("(N)", object)), fmi2Error);
    PyGILState_Release(gil);
    if (status <= fmi2Warning) {
        c->discarded = 0;
        c->mode = (enum Mode)mode;      /* the instance is where the state was taken */
    }
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    COMPONENT(c, comp);
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    pthread_mutex_lock(&registry_lock);
    State *s = find_state(*FMUstate);
    State **slot = s ? state_slot(c, s) : NULL;
    if (slot != NULL) *slot = s->next;
    pthread_mutex_unlock(&registry_lock);
    if (slot == NULL) {
        logf_(c, fmi2Error, "fmi2FreeFMUstate: %p is not an FMU state of this instance", *FMUstate);
        return fmi2Error;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    Py_XDECREF(s->object);
    PyGILState_Release(gil);
    s->magic = 0;
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

/* The slave's bytes of a state (new reference), or NULL with the failure logged. GIL held. */
static PyObject *state_bytes(Instance *c, fmi2FMUstate FMUstate) {
    pthread_mutex_lock(&registry_lock);
    State *s = find_state(FMUstate);
    PyObject *object = s ? s->object : NULL;
    Py_XINCREF(object);
    pthread_mutex_unlock(&registry_lock);
    if (object == NULL) {
        logf_(c, fmi2Error, "%p is not an FMU state of %s", FMUstate, PANTOCAT_MODEL_IDENTIFIER);
        return NULL;
    }
    PyObject *bytes = call_method(c, "_fmu_state_to_bytes", Py_BuildValue("(N)", object));
    if (drain_log(c) > fmi2Warning) Py_CLEAR(bytes); /* the slave refused the state (reason logged) */
    if (bytes != NULL && !PyBytes_Check(bytes)) {
        logf_(c, fmi2Error, "the slave's _fmu_state_to_bytes did not return bytes");
        Py_CLEAR(bytes);
    }
    return bytes;
}

/* The mode a state was saved in (FAILED for an unknown state). */
static int state_mode(fmi2FMUstate FMUstate) {
    pthread_mutex_lock(&registry_lock);
    State *s = find_state(FMUstate);
    int mode = s ? s->mode : FAILED;
    pthread_mutex_unlock(&registry_lock);
    return mode;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    COMPONENT(c, comp);
    if (size == NULL) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = state_bytes(c, FMUstate);
    if (bytes != NULL) *size = STATE_HEADER_SIZE + (size_t)PyBytes_GET_SIZE(bytes);
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    return bytes != NULL ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    COMPONENT(c, comp);
    if (serializedState == NULL) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = state_bytes(c, FMUstate);
    fmi2Status status = fmi2Error;
    if (bytes != NULL) {
        size_t n = (size_t)PyBytes_GET_SIZE(bytes);
        if (size < STATE_HEADER_SIZE + n) {
            logf_(c, fmi2Error, "fmi2SerializeFMUstate: %zu bytes given, %zu needed", size, STATE_HEADER_SIZE + n);
        } else {
            memcpy(serializedState, STATE_HEADER, sizeof STATE_HEADER);
            memcpy(serializedState + sizeof STATE_HEADER, PANTOCAT_GUID, sizeof PANTOCAT_GUID);
            serializedState[STATE_HEADER_SIZE - 1] = (fmi2Byte)state_mode(FMUstate);
            memcpy(serializedState + STATE_HEADER_SIZE, PyBytes_AS_STRING(bytes), n);
            status = fmi2OK;
        }
    }
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    return status;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    COMPONENT(c, comp);
    if (FMUstate == NULL || serializedState == NULL || size < STATE_HEADER_SIZE ||
        memcmp(serializedState, STATE_HEADER, sizeof STATE_HEADER) != 0 ||
        memcmp(serializedState + sizeof STATE_HEADER, PANTOCAT_GUID, sizeof PANTOCAT_GUID) != 0 ||
        (unsigned char)serializedState[STATE_HEADER_SIZE - 1] >= N_MODES) {
        logf_(c, fmi2Error, "fmi2DeSerializeFMUstate: not a serialized state of %s (GUID %s)",
              PANTOCAT_MODEL_IDENTIFIER, PANTOCAT_GUID);
        return fmi2Error;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = PyBytes_FromStringAndSize((const char *)serializedState + STATE_HEADER_SIZE,
                                                (Py_ssize_t)(size - STATE_HEADER_SIZE));
    PyObject *object = bytes ? call_method(c, "_fmu_state_from_bytes", Py_BuildValue("(N)", bytes)) : NULL;
    fmi2Status status = drain_log(c);
    if (object == NULL) status = fmi2Error;
    if (status <= fmi2Warning) {
        State *s = calloc(1, sizeof(State));
        if (s == NULL) {
            Py_DECREF(object);
            status = fmi2Error;
        } else {
            s->magic = STATE_MAGIC;
            s->object = object;
            s->mode = (unsigned char)serializedState[STATE_HEADER_SIZE - 1];
            pthread_mutex_lock(&registry_lock);
            s->next = c->states;
            c->states = s;
            pthread_mutex_unlock(&registry_lock);
            *FMUstate = s;
        }
    } else {
        Py_XDECREF(object);
        status = fmi2Error;
    }
    PyGILState_Release(gil);
    return status;
}

/* ------------------------------------------------------------- FMI: stepping */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    COMPONENT(c, comp);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in_mode(c, "fmi2DoStep", M(STEPPING))) return fmi2Error;
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || communicationStepSize <= 0) {
        logf_(c, fmi2Error, "fmi2DoStep: communication point %g s and step size %g s: the step size must be "
              "a finite number > 0", currentCommunicationPoint, communicationStepSize);
        return fmi2Error;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *args = Py_BuildValue("(dd)", currentCommunicationPoint, communicationStepSize);
    fmi2Status status = outcome(c, call_method(c, "do_step", args), fmi2Discard);
    PyGILState_Release(gil);
    if (status <= fmi2Warning) {
        c->time = c->last_successful = currentCommunicationPoint + communicationStepSize;
        c->discarded = 0;
    } else if (status == fmi2Discard) {
        c->last_successful = currentCommunicationPoint;
        c->discarded = 1;
    } else {
        c->mode = FAILED;
    }
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    COMPONENT(c, comp);
    logf_(c, fmi2Error, "fmi2CancelStep: steps are never asynchronous in this FMU");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    COMPONENT(c, comp);
    if (value == NULL) return fmi2Error;
    if (s == fmi2DoStepStatus) {
        *value = c->discarded ? fmi2Discard : fmi2OK;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    COMPONENT(c, comp);
    if (value == NULL || s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->last_successful;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    COMPONENT(c, comp);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    COMPONENT(c, comp);
    if (value == NULL || s != fmi2Terminated) return fmi2Discard;
    /* a refused step can be retried after a state rollback: terminated only when the slave says it
     * cannot go on (its _failed attribute) or the instance failed */
    int failed = c->mode == FAILED;
    if (!failed && c->discarded) {
        PyGILState_STATE gil = PyGILState_Ensure();
        PyObject *flag = PyObject_GetAttrString(c->slave, "_failed");
        failed = flag != NULL && PyObject_IsTrue(flag) == 1;
        Py_XDECREF(flag);
        PyErr_Clear();
        PyGILState_Release(gil);
    }
    *value = failed ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    COMPONENT(c, comp);
    (void)s;
    (void)value;
    return fmi2Discard;
}

static fmi2Status unsupported(fmi2Component comp, const char *call) {
    COMPONENT(c, comp);
    logf_(c, fmi2Error, "%s: not supported by this FMU", call);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return unsupported(comp, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(comp, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(comp, "fmi2GetRealOutputDerivatives");
}
