/* armdyn's call path from Python into generated C entry points.
 *
 * One small CPython extension for every model: an Entry object holds the address of one
 * generated function `int NAME_key(const double *in..., double *out...)`, the sizes of its
 * inputs and the shapes of its outputs. Calling it checks each argument cheaply (a float64,
 * C-contiguous, aligned numpy array of the right size with finite values), calls the C
 * function and returns the output array(s). Anything else -- a list, another dtype, a wrong
 * size, a non-finite value, a bad `out=` -- is handed to a Python fallback that converts or
 * raises armdyn's usual one-line error. The generated C itself knows nothing of Python.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define MAX_IN 8
#define MAX_OUT 4

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    void *fn;
    int n_in, n_out, n_required;
    Py_ssize_t in_size[MAX_IN];
    int out_ndim[MAX_OUT];
    npy_intp out_dims[MAX_OUT][2];
    PyObject *defaults; /* tuple: values of the trailing optional inputs */
    PyObject *fallback; /* callable(*args, out=None) */
    PyObject *doc;
} Entry;

typedef const double *cd;
typedef double *md;

/* Call fn with exactly its prototype: n_in `const double *` then n_out `double *`. */
static int call_fn(void *fn, int n_in, int n_out, cd *x, md *y) {
#define A1 x[0]
#define A2 A1, x[1]
#define A3 A2, x[2]
#define A4 A3, x[3]
#define A5 A4, x[4]
#define A6 A5, x[5]
#define A7 A6, x[6]
#define A8 A7, x[7]
#define T1 cd
#define T2 T1, cd
#define T3 T2, cd
#define T4 T3, cd
#define T5 T4, cd
#define T6 T5, cd
#define T7 T6, cd
#define T8 T7, cd
#define CASE(I, O, TO, AO) \
    case (I) * 16 + (O): return ((int (*)(T##I, TO))fn)(A##I, AO);
#define OUTS(I) \
    CASE(I, 1, md, y[0]) \
    CASE(I, 2, md MDSEP md, y[0] MDSEP y[1]) \
    CASE(I, 3, md MDSEP md MDSEP md, y[0] MDSEP y[1] MDSEP y[2]) \
    CASE(I, 4, md MDSEP md MDSEP md MDSEP md, y[0] MDSEP y[1] MDSEP y[2] MDSEP y[3])
#define MDSEP ,
    switch (n_in * 16 + n_out) {
        OUTS(1) OUTS(2) OUTS(3) OUTS(4) OUTS(5) OUTS(6) OUTS(7) OUTS(8)
        default: return -100;
    }
}

static PyObject *to_fallback(Entry *self, PyObject *const *args, size_t nargsf,
                             PyObject *kwnames) {
    return PyObject_Vectorcall(self->fallback, args, nargsf, kwnames);
}

static int good_input(PyObject *obj, Py_ssize_t size) {
    if (!PyArray_CheckExact(obj)) return 0;
    PyArrayObject *arr = (PyArrayObject *)obj;
    if (PyArray_TYPE(arr) != NPY_DOUBLE || !PyArray_ISCARRAY_RO(arr) ||
        PyArray_SIZE(arr) != size || PyArray_NDIM(arr) > 2)
        return 0;
    const double *d = (const double *)PyArray_DATA(arr);
    for (Py_ssize_t i = 0; i < size; ++i)
        if (!isfinite(d[i])) return 0;
    return 1;
}

static int good_output(PyObject *obj, int ndim, const npy_intp *dims) {
    if (!PyArray_CheckExact(obj)) return 0;
    PyArrayObject *arr = (PyArrayObject *)obj;
    if (PyArray_TYPE(arr) != NPY_DOUBLE || !PyArray_ISCARRAY(arr) || PyArray_NDIM(arr) != ndim)
        return 0;
    for (int k = 0; k < ndim; ++k)
        if (PyArray_DIMS(arr)[k] != dims[k]) return 0;
    return 1;
}

static PyObject *entry_vectorcall(PyObject *callable, PyObject *const *args, size_t nargsf,
                                  PyObject *kwnames) {
    Entry *self = (Entry *)callable;
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);
    PyObject *out_arg = NULL;
    if (kwnames != NULL) {
        Py_ssize_t nk = PyTuple_GET_SIZE(kwnames);
        if (nk != 1 || !PyUnicode_Check(PyTuple_GET_ITEM(kwnames, 0)) ||
            PyUnicode_CompareWithASCIIString(PyTuple_GET_ITEM(kwnames, 0), "out") != 0)
            return to_fallback(self, args, nargsf, kwnames);
        out_arg = args[nargs];
        if (out_arg == Py_None) out_arg = NULL;
    }
    if (nargs < self->n_required || nargs > self->n_in)
        return to_fallback(self, args, nargsf, kwnames);
    cd x[MAX_IN];
    for (int i = 0; i < self->n_in; ++i) {
        PyObject *obj = i < nargs ? args[i] : Py_None;
        if (obj == Py_None && i >= self->n_required)
            obj = PyTuple_GET_ITEM(self->defaults, i - self->n_required);
        if (!good_input(obj, self->in_size[i])) return to_fallback(self, args, nargsf, kwnames);
        x[i] = (cd)PyArray_DATA((PyArrayObject *)obj);
    }
    PyObject *outs[MAX_OUT] = {NULL};
    md y[MAX_OUT];
    if (out_arg != NULL) {
        if (self->n_out == 1) {
            if (!good_output(out_arg, self->out_ndim[0], self->out_dims[0]))
                return to_fallback(self, args, nargsf, kwnames);
            outs[0] = out_arg;
            Py_INCREF(out_arg);
        } else {
            if (!PyTuple_CheckExact(out_arg) || PyTuple_GET_SIZE(out_arg) != self->n_out)
                return to_fallback(self, args, nargsf, kwnames);
            for (int k = 0; k < self->n_out; ++k)
                if (!good_output(PyTuple_GET_ITEM(out_arg, k), self->out_ndim[k],
                                 self->out_dims[k]))
                    return to_fallback(self, args, nargsf, kwnames);
            for (int k = 0; k < self->n_out; ++k) {
                outs[k] = PyTuple_GET_ITEM(out_arg, k);
                Py_INCREF(outs[k]);
            }
        }
    } else {
        for (int k = 0; k < self->n_out; ++k) {
            outs[k] = PyArray_SimpleNew(self->out_ndim[k], self->out_dims[k], NPY_DOUBLE);
            if (outs[k] == NULL) {
                for (int j = 0; j < k; ++j) Py_DECREF(outs[j]);
                return NULL;
            }
        }
    }
    for (int k = 0; k < self->n_out; ++k) y[k] = (md)PyArray_DATA((PyArrayObject *)outs[k]);
    int status = call_fn(self->fn, self->n_in, self->n_out, x, y);
    if (status != 0) {
        for (int k = 0; k < self->n_out; ++k) Py_DECREF(outs[k]);
        return to_fallback(self, args, nargsf, kwnames); /* it reports the status */
    }
    if (self->n_out == 1) return outs[0];
    PyObject *tuple = PyTuple_New(self->n_out);
    if (tuple == NULL) {
        for (int k = 0; k < self->n_out; ++k) Py_DECREF(outs[k]);
        return NULL;
    }
    for (int k = 0; k < self->n_out; ++k) PyTuple_SET_ITEM(tuple, k, outs[k]);
    return tuple;
}

static int entry_init(Entry *self, PyObject *args, PyObject *kw) {
    static char *names[] = {"address", "in_sizes", "out_shapes", "defaults", "fallback",
                            "doc", NULL};
    unsigned long long address;
    PyObject *in_sizes, *out_shapes, *defaults, *fallback, *doc = Py_None;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "KO!O!O!O|O", names, &address,
                                     &PyTuple_Type, &in_sizes, &PyTuple_Type, &out_shapes,
                                     &PyTuple_Type, &defaults, &fallback, &doc))
        return -1;
    Py_ssize_t n_in = PyTuple_GET_SIZE(in_sizes), n_out = PyTuple_GET_SIZE(out_shapes);
    Py_ssize_t n_def = PyTuple_GET_SIZE(defaults);
    if (address == 0 || n_in < 1 || n_in > MAX_IN || n_out < 1 || n_out > MAX_OUT ||
        n_def > n_in || !PyCallable_Check(fallback)) {
        PyErr_SetString(PyExc_ValueError, "bad Entry definition");
        return -1;
    }
    self->fn = (void *)(uintptr_t)address;
    self->n_in = (int)n_in;
    self->n_out = (int)n_out;
    self->n_required = (int)(n_in - n_def);
    for (Py_ssize_t i = 0; i < n_in; ++i) {
        self->in_size[i] = PyLong_AsSsize_t(PyTuple_GET_ITEM(in_sizes, i));
        if (self->in_size[i] < 1) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "bad input size");
            return -1;
        }
    }
    for (Py_ssize_t k = 0; k < n_out; ++k) {
        PyObject *shape = PyTuple_GET_ITEM(out_shapes, k);
        if (!PyTuple_Check(shape) || PyTuple_GET_SIZE(shape) < 1 || PyTuple_GET_SIZE(shape) > 2) {
            PyErr_SetString(PyExc_ValueError, "output shapes are tuples of 1 or 2 sizes");
            return -1;
        }
        self->out_ndim[k] = (int)PyTuple_GET_SIZE(shape);
        for (int d = 0; d < self->out_ndim[k]; ++d) {
            self->out_dims[k][d] = PyLong_AsSsize_t(PyTuple_GET_ITEM(shape, d));
            if (self->out_dims[k][d] < 1) {
                if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "bad output size");
                return -1;
            }
        }
    }
    Py_INCREF(defaults);
    Py_XSETREF(self->defaults, defaults);
    Py_INCREF(fallback);
    Py_XSETREF(self->fallback, fallback);
    Py_INCREF(doc);
    Py_XSETREF(self->doc, doc);
    self->vectorcall = entry_vectorcall;
    return 0;
}

static int entry_traverse(Entry *self, visitproc visit, void *arg) {
    Py_VISIT(self->defaults);
    Py_VISIT(self->fallback);
    Py_VISIT(self->doc);
    return 0;
}

static int entry_clear(Entry *self) {
    Py_CLEAR(self->defaults);
    Py_CLEAR(self->fallback);
    Py_CLEAR(self->doc);
    return 0;
}

static void entry_dealloc(Entry *self) {
    PyObject_GC_UnTrack(self);
    entry_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *entry_get_doc(Entry *self, void *closure) {
    (void)closure;
    PyObject *doc = self->doc ? self->doc : Py_None;
    Py_INCREF(doc);
    return doc;
}

static PyGetSetDef entry_getset[] = {
    {"__doc__", (getter)entry_get_doc, NULL, NULL, NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject EntryType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "armdyn_fastcall.Entry",
    .tp_basicsize = sizeof(Entry),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)entry_init,
    .tp_dealloc = (destructor)entry_dealloc,
    .tp_traverse = (traverseproc)entry_traverse,
    .tp_clear = (inquiry)entry_clear,
    .tp_call = PyVectorcall_Call,
    .tp_vectorcall_offset = offsetof(Entry, vectorcall),
    .tp_getset = entry_getset,
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "armdyn_fastcall", "Fast calls into generated C entry points.",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_armdyn_fastcall(void) {
    import_array();
    if (PyType_Ready(&EntryType) < 0) return NULL;
    PyObject *m = PyModule_Create(&moduledef);
    if (m == NULL) return NULL;
    Py_INCREF(&EntryType);
    if (PyModule_AddObject(m, "Entry", (PyObject *)&EntryType) < 0) {
        Py_DECREF(&EntryType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
