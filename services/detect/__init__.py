"""detect: find robots and people in RGB frames.

Pure core
---------
* :mod:`services.detect.postprocess` -- letterboxing, vectorised NMS, decoding
  of YOLOv5 / YOLOv8 / Darknet outputs into :class:`shared.messages.Box`.
* :mod:`services.detect.backends` -- the :class:`~services.detect.backends.Detector`
  interface and its three backends (builtin ONNX, darknet via OpenCV DNN,
  user ONNX via onnxruntime).
* :mod:`services.detect.share` -- which worker of N processes which frame.
* :mod:`services.detect.dataset_io` -- the YOLO/Darknet text-label dataset format.
* :mod:`services.detect.metrics` -- AP50 per class.
* :mod:`services.detect.tools` -- YOLO datasets and AP50 evaluation from labelled frames;
  ``waggle detector train|eval|export-dataset`` (:mod:`sim_bridge.detector`) feeds them simulator
  renders, and :mod:`sim_bridge.checks.detect_bench` gives the speed figures.

Thin shells
-----------
* :mod:`services.detect.service` -- ``waggle detect`` (zenoh service).

Training (:mod:`services.detect.train`, :mod:`services.detect.model_def`) is the
only part that imports torch (the ``train`` extra); run time needs onnxruntime only.
"""
