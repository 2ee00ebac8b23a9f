"""Open a USD file with Pixar's own USD library (the usd-core package) and print, as JSON,
what the tests check: every UsdValidation validator's findings (as usdchecker runs them
in 26.x: all registered validators in one context; 26.x has no ComplianceChecker any
more), the stage metadata, and every mesh, camera and light with its world transform and attributes,
time samples included.

Usage: python3 inspect_usd.py FILE
"""

import json
import sys

from pxr import Gf, Usd, UsdGeom, UsdLux, UsdValidation


def validation(stage):
    registry = UsdValidation.ValidationRegistry()
    validators = registry.GetOrLoadAllValidators()
    context = UsdValidation.ValidationContext(validators)
    found = []
    for error in context.Validate(stage):
        kind = str(error.GetType()).split(".")[-1]
        found.append(
            {
                "type": kind,
                "validator": error.GetValidator().GetMetadata().name
                if error.GetValidator()
                else "",
                "message": error.GetMessage(),
            }
        )
    return {"validators": len(validators), "findings": found}


def vec(v):
    return [float(x) for x in v]


def samples(attr):
    times = attr.GetTimeSamples()
    out = []
    for t in times:
        v = attr.Get(t)
        if isinstance(v, (Gf.Quatf, Gf.Quatd)):
            v = [v.GetReal()] + vec(v.GetImaginary())
        elif hasattr(v, "__len__"):
            v = vec(v)
        else:
            v = float(v)
        out.append([t, v])
    return out


def main():
    path = sys.argv[1]
    stage = Usd.Stage.Open(path)
    if stage is None:
        print(json.dumps({"opened": False}))
        return
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    report = {
        "opened": True,
        "validation": validation(stage),
        "upAxis": UsdGeom.GetStageUpAxis(stage),
        "metersPerUnit": UsdGeom.GetStageMetersPerUnit(stage),
        "timeCodesPerSecond": stage.GetTimeCodesPerSecond(),
        "hasTimeCodes": stage.HasAuthoredTimeCodeRange(),
        "startTimeCode": stage.GetStartTimeCode(),
        "endTimeCode": stage.GetEndTimeCode(),
        "defaultPrim": str(stage.GetDefaultPrim().GetPath()) if stage.GetDefaultPrim() else "",
        "subLayers": list(stage.GetRootLayer().subLayerPaths),
        "layers": [layer.identifier for layer in stage.GetLayerStack()],
        "meshes": [],
        "cameras": [],
        "lights": [],
        "prims": [],
    }
    for prim in stage.TraverseAll():
        report["prims"].append(
            {
                "path": str(prim.GetPath()),
                "type": str(prim.GetTypeName()),
                "active": prim.IsActive(),
                "attributes": {
                    a.GetName(): str(a.Get())
                    for a in prim.GetAttributes()
                    if a.HasAuthoredValue()
                },
            }
        )
        if not prim.IsActive():
            continue
        world = cache.GetLocalToWorldTransform(prim) if prim.IsA(UsdGeom.Xformable) else None
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            points = mesh.GetPointsAttr().Get() or []
            normals = mesh.GetNormalsAttr().Get() or []
            st = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st")
            binding = prim.GetRelationship("material:binding")
            material = ""
            if binding and binding.GetTargets():
                material = str(binding.GetTargets()[0])
            lo = [min(p[k] for p in points) for k in range(3)] if points else [0, 0, 0]
            hi = [max(p[k] for p in points) for k in range(3)] if points else [0, 0, 0]
            wlo = world.Transform(Gf.Vec3d(*lo)) if points else Gf.Vec3d(0)
            whi = world.Transform(Gf.Vec3d(*hi)) if points else Gf.Vec3d(0)
            report["meshes"].append(
                {
                    "path": str(prim.GetPath()),
                    "points": len(points),
                    "faces": len(mesh.GetFaceVertexCountsAttr().Get() or []),
                    "normals": len(normals),
                    "st": len(st.Get() or []) if st and st.IsDefined() else 0,
                    "material": material,
                    "worldCorners": [vec(wlo), vec(whi)],
                }
            )
        elif prim.IsA(UsdGeom.Camera):
            cam = UsdGeom.Camera(prim)
            report["cameras"].append(
                {
                    "path": str(prim.GetPath()),
                    "position": vec(world.ExtractTranslation()),
                    "focalLength": cam.GetFocalLengthAttr().Get(),
                    "verticalAperture": cam.GetVerticalApertureAttr().Get(),
                    "horizontalAperture": cam.GetHorizontalApertureAttr().Get(),
                    "forward": vec(world.TransformDir(Gf.Vec3d(0, 0, -1)).GetNormalized()),
                }
            )
        elif prim.HasAPI(UsdLux.LightAPI):
            light = UsdLux.LightAPI(prim)
            temp = light.GetColorTemperatureAttr().Get()
            shaping = UsdLux.ShapingAPI(prim)
            entry = {
                "path": str(prim.GetPath()),
                "type": str(prim.GetTypeName()),
                "position": vec(world.ExtractTranslation()),
                "forward": vec(world.TransformDir(Gf.Vec3d(0, 0, -1)).GetNormalized()),
                "intensity": light.GetIntensityAttr().Get(),
                "exposure": light.GetExposureAttr().Get(),
                "normalize": light.GetNormalizeAttr().Get(),
                "color": vec(light.GetColorAttr().Get()),
                "enableColorTemperature": light.GetEnableColorTemperatureAttr().Get(),
                "colorTemperature": temp,
                "blackbody": vec(UsdLux.BlackbodyTemperatureAsRgb(temp)),
                "hasShaping": prim.HasAPI(UsdLux.ShapingAPI),
                "coneAngle": shaping.GetShapingConeAngleAttr().Get(),
                "coneSoftness": shaping.GetShapingConeSoftnessAttr().Get(),
                "radius": prim.GetAttribute("inputs:radius").Get()
                if prim.HasAttribute("inputs:radius")
                else None,
                "treatAsPoint": prim.GetAttribute("treatAsPoint").Get()
                if prim.HasAttribute("treatAsPoint")
                else None,
                "angle": prim.GetAttribute("inputs:angle").Get()
                if prim.HasAttribute("inputs:angle")
                else None,
                "samples": {},
            }
            for name in [
                "xformOp:translate",
                "xformOp:orient",
                "inputs:intensity",
                "inputs:color",
                "inputs:colorTemperature",
                "inputs:shaping:cone:angle",
                "inputs:radius",
            ]:
                attr = prim.GetAttribute(name)
                if attr and attr.GetNumTimeSamples() > 0:
                    entry["samples"][name] = samples(attr)
            report["lights"].append(entry)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
