# One catalogue run as a RayJob (KubeRay operator, ray.io/v1): the operator creates the
# cluster, runs the entrypoint on the head, and deletes the cluster when it ends.  UNTESTED:
# written from the KubeRay documentation; no Kubernetes cluster was available where this
# project is built.  Image: see raycluster.yaml.
#
# Rerunning the same RayJob resumes: --skip-existing skips every mesh already in the bucket and
# keeps its row of results.jsonl.  The job's exit status is disn's: 0 all inputs done, 1 some
# failed (listed in results.jsonl with their error), 2 usage, 4 output, 5 model.
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: disn-catalogue
spec:
  entrypoint: >-
    disn batch s3://bucket/catalogue/photos.parquet --column image_uri
    -o s3://bucket/catalogue/meshes/ --format glb --resolution 256
    --ray-address auto --skip-existing
  shutdownAfterJobFinishes: true
  ttlSecondsAfterFinished: 600
  backoffLimit: 1
  rayClusterSpec:
    rayVersion: "2.61.0"
    headGroupSpec:
      rayStartParams:
        num-cpus: "0"
      template:
        spec:
          containers:
            - name: ray-head
              image: registry.example.com/disn-ray:latest
              resources:
                requests: {cpu: "1", memory: "2Gi"}
                limits: {cpu: "1", memory: "2Gi"}
    workerGroupSpecs:
      - groupName: cpu
        replicas: 16
        minReplicas: 16
        maxReplicas: 16
        rayStartParams: {}
        template:
          spec:
            containers:
              - name: ray-worker
                image: registry.example.com/disn-ray:latest
                resources:
                  requests: {cpu: "8", memory: "8Gi"}
                  limits: {cpu: "8", memory: "8Gi"}
